# Every built-in scheduler planned for trace and for log-det on a square patrol, v_max swept.
name: square-objectives
description: >-
  An 800 m square patrol (a closed polygon, 200 m sides, flown counter-clockwise from the origin) over 10
  random points on the path, seen by a downward sensor with a 12 m disk footprint. constant, first-order,
  knockdown and periodic-riccati each plan for trace and for log-det; every schedule is evaluated under
  both, in the time domain and exactly, with v_max swept over 10, 20 and 40 m/s.
notes:
  - "Values the paper leaves open use the project defaults (docs/paper-notes): rate 1 Hz, v_min 0.1 m/s,
    initial covariance diag(V)."
  - "At 40 m/s a 24 m sensing region takes 0.6 s, less than one sampling period, so constant speed misses
    some points on some passes and its steady state is unbounded for them: the report counts such results
    apart (column unbounded)."
  - "A scheduler that refuses a trial (a PlanningError) leaves a failure row with the reason in the error
    column of results.csv and the experiment goes on (on_error: record)."
seed: 7
trials: 6
scenario:
  path: {type: polygon, waypoints: [[0.0, 0.0], [200.0, 0.0], [200.0, 200.0], [0.0, 200.0]]}
  footprint: {type: disk, radius: 12.0}
  points: {count: 10, sampler: whole-set}
  process: {type: wiener, low: 0.0, high: 1.0}
  sensor: {rate: 1.0, V: 10.0}
  vehicle: {v_min: 0.1, v_max: 20.0}
schedulers:
  - {type: constant, segments: 160}
  - {type: first-order, segments: 160}
  - {type: knockdown, segments: 160}
  - {type: periodic-riccati, segments: 160}
objectives: [trace, log-det]
evaluation:
  method: [simulate, exact]
  duration: 600.0
  window: 200.0
  initial_positions: [0.0, 10.0, 20.0]
sweep:
  vehicle.v_max: [10.0, 20.0, 40.0]
