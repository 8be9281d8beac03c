# Spatially correlated process noise: periodic-riccati against knockdown on the exact spectral radius.
name: correlated
description: >-
  N = 6 points on the paper's 500 m circle with W_ij = sqrt(W_i W_j) exp(-d_ij^2 / (2 * 80^2)), d the arc
  distance in m, W_i ~ U[0, 1], plus a nugget of 1 % of the mean variance on the diagonal. knockdown plans
  from diag(W) (its bound does not cover a full W); periodic-riccati starts from knockdown's counts and
  improves them by local search on the exact worst case over sampling phases (lifted DARE).
notes:
  - "Values the paper leaves open use the project defaults (docs/paper-notes): rate 1 Hz, v_min 0.1 m/s,
    initial covariance diag(V)."
  - "The nugget keeps W well conditioned for the DARE (a squared-exponential W is nearly singular)."
  - "Compare the rows evaluator = exact, objective = spectral-radius; docs/baselines.md has the figures."
seed: 2020
trials: 20
scenario:
  path: {type: circle, perimeter: 500.0}
  footprint: {type: camera-rectangle, along: 30.0, across: 17.32}
  points: {count: 6, sampler: whole-set}
  process: {type: wiener, low: 0.0, high: 1.0, correlation_length: 80.0, distance: arc, nugget: 0.01}
  sensor: {rate: 1.0, V: 10.0}
  vehicle: {v_min: 0.1, v_max: 30.0}
schedulers:
  - {type: knockdown, segments: 200}
  - {type: periodic-riccati, segments: 200}
  - {type: constant, segments: 200}
objectives: [spectral-radius]
evaluation:
  method: [exact, simulate]
  duration: 600.0
  window: 150.0
  initial_positions: [0.0, 6.0, 12.0, 18.0, 24.0]
  initial_covariance: V
executor: processes
