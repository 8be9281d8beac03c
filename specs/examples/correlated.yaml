# Spatially correlated process noise: periodic-riccati against knockdown on the exact spectral radius.
# The scenario is that of constant.yaml but for W (and the seed); this spec states only what differs.
extends: constant.yaml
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
  process: {type: wiener, low: 0.0, high: 1.0, correlation_length: 80.0, distance: arc, nugget: 0.01}
schedulers:
  - {type: knockdown, segments: 200}
  - {type: periodic-riccati, segments: 200}
  - {type: constant, segments: 200}
evaluation:
  method: [exact, simulate]
