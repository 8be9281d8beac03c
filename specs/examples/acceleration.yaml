# The paper's nominal scenario flown by vehicles with acceleration limits: a_max 1, 2, 5, 10 m/s^2 and unlimited.
name: acceleration
description: >-
  The paper's nominal comparison (N = 6 on the 500 m circle, V = 10, v_max = 30 m/s, W_i ~ U[0, 1]) with
  the vehicle's acceleration limit swept over 1, 2, 5 and 10 m/s^2 and unlimited (null). Every
  schedule is flown as a trajectory within the limit: knockdown plans with the braking in its cycle-time
  model; the other schedulers plan as before and fly the fastest trajectory within their plan.
notes:
  - "Values the paper leaves open use the project defaults: rate 1 Hz, v_min 0.1 m/s, initial covariance diag(V)."
  - "docs/acceleration.md (python docs/scripts/acceleration.py) tabulates the medians, the bounds and cycle times."
seed: 2019
trials: 20
scenario:
  path: {type: circle, perimeter: 500.0}
  footprint: {type: camera-rectangle, along: 30.0, across: 17.32}
  points: {count: 6, sampler: whole-set}
  process: {type: wiener, low: 0.0, high: 1.0}
  sensor: {rate: 1.0, V: 10.0}
  vehicle: {v_min: 0.1, v_max: 30.0}
schedulers:
  - {type: constant, segments: 200}
  - {type: first-order, segments: 200}
  - {type: knockdown, segments: 200}
  - {type: periodic-riccati, segments: 200}
objectives: [spectral-radius]
evaluation:
  method: [simulate, exact]
  duration: 600.0
  window: 150.0
  initial_positions: [0.0, 6.0, 12.0]
  initial_covariance: V
sweep:
  vehicle.a_max: [1.0, 2.0, 5.0, 10.0, null]
