# A smooth closed flight path (periodic cubic spline) with a camera turned on its mount.
name: spline
description: >-
  A closed periodic cubic spline through 7 waypoints around a field (arc-length parameterised), a
  downward camera at 15 m with 45/30 degree half-angle fields of view yawed 30 degrees off the track,
  6 random points on the path.
notes:
  - "Camera sizes from half-angles: 2 * 15 * tan 45 = 30 m by 2 * 15 * tan 30 = 17.32 m (docs/paper-notes)."
  - "Values the paper leaves open use the project defaults: rate 1 Hz, v_min 0.1 m/s, initial covariance diag(V)."
seed: 21
trials: 4
scenario:
  path:
    type: spline
    waypoints: [[0.0, 0.0], [120.0, -20.0], [220.0, 10.0], [250.0, 90.0], [170.0, 160.0], [60.0, 140.0],
                [-20.0, 80.0]]
  footprint: {type: camera-rectangle, altitude: 15.0, half_fov_along_deg: 45.0, half_fov_across_deg: 30.0,
              yaw_deg: 30.0}
  points: {count: 6}
  process: {type: wiener, low: 0.0, high: 1.0}
  sensor: {rate: 1.0, V: 10.0}
  vehicle: {v_min: 0.1, v_max: 30.0}
schedulers:
  - {type: constant, segments: 200}
  - {type: knockdown, segments: 200}
objectives: [spectral-radius]
evaluation:
  method: simulate
  duration: 600.0
  window: 150.0
  initial_positions: [0.0, 6.0, 12.0, 18.0, 24.0]
executor: processes
