# Points that forget: the nominal scenario with an Ornstein-Uhlenbeck process, time constants 10, 60, 600 s and infinity.
name: ornstein-uhlenbeck
description: >-
  The paper's nominal scenario (N = 6 on the 500 m circle, V = 10, v_max = 30 m/s) with points that revert
  to their mean: x_i' = -x_i / tau + w_i, W_i ~ U[0, 1] per second as for the random walk, and the time
  constant tau swept over 10, 60 and 600 s and infinity (the random walk itself). A point that forgets
  quickly saturates at its stationary variance W_i tau / 2 and is worth less dwell.
notes:
  - "Values the paper leaves open use the project defaults: rate 1 Hz, v_min 0.1 m/s, initial covariance diag(V)."
  - "docs/process-models.md (python docs/scripts/process_models.py) shows knockdown's dwell and the ranking."
seed: 2019
trials: 20
scenario:
  path: {type: circle, perimeter: 500.0}
  footprint: {type: camera-rectangle, along: 30.0, across: 17.32}
  points: {count: 6, sampler: whole-set}
  process: {type: ornstein-uhlenbeck, low: 0.0, high: 1.0, tau: .inf}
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
  process.tau: [10.0, 60.0, 600.0, .inf]
