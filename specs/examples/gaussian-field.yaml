# A spatio-temporal Gaussian field: 20 points, space length scale 80 m, time constant 120 s.
name: gaussian-field
description: >-
  20 points on a 1000 m circle observing a separable spatio-temporal Gaussian field: stationary variance 1,
  exponential in time with time constant 120 s, squared-exponential in space with length scale 80 m along
  the path, plus a 1 % nugget. The state-space form has A = -I / 120 and a full W; neighbouring points
  share information, which periodic-riccati (exact lifted Riccati objective) can exploit and knockdown
  (planned on the diagonal) cannot.
notes:
  - "Values the paper leaves open use the project defaults: rate 1 Hz, v_min 0.1 m/s, initial covariance diag(V)."
  - "docs/process-models.md (python docs/scripts/process_models.py) reports what periodic-riccati wins here."
  - "20 regions of 30 m take 60 % of the loop: the points are placed one at a time (sampler: sequential),
    which is a different distribution from the paper's whole-set redraw."
seed: 2021
trials: 5
scenario:
  path: {type: circle, perimeter: 1000.0}
  footprint: {type: camera-rectangle, along: 30.0, across: 17.32}
  points: {count: 20, sampler: sequential}
  process: {type: gaussian-field, variance: 1.0, time_constant: 120.0, length_scale: 80.0, distance: arc, nugget: 0.01}
  sensor: {rate: 1.0, V: 1.0}
  vehicle: {v_min: 0.1, v_max: 30.0}
schedulers:
  - {type: constant, segments: 400}
  - {type: first-order, segments: 400}
  - {type: knockdown, segments: 400}
  - {type: periodic-riccati, segments: 400}
objectives: [spectral-radius]
evaluation:
  method: [simulate, exact]
  duration: 900.0
  window: 300.0
  initial_positions: [0.0, 50.0, 100.0]
  initial_covariance: V
