# A coupled drift: points that forget and exchange with their neighbours (a full A), which knockdown's
# bound does not cover; periodic-riccati plans on it.
name: coupled-drift
description: >-
  The paper's nominal scenario (N = 6 on the 500 m circle, V = 10, v_max = 30 m/s, W_i ~ U[0, 1]) with
  Ornstein-Uhlenbeck points (time constant 120 s) that also move towards their neighbours' values:
  x_i' = -x_i / 120 + kappa sum_j c_ij (x_j - x_i) + w_i with kappa = 0.02 per second and
  c_ij = exp(-d_ij^2 / (2 * 100^2)) over the distance along the path, so A = -I / 120 - kappa L is a full,
  symmetric, stable matrix. Knockdown refuses it (its bound needs each point's own dynamics) and names
  periodic-riccati, which starts from knockdown's dwell counts on the diagonal part of A and searches on
  the exact steady state of the coupled model.
notes:
  - "Values the paper leaves open use the project defaults: rate 1 Hz, v_min 0.1 m/s, initial covariance diag(V)."
  - "knockdown is listed to show its refusal: every trial leaves a failure row naming the scheduler that plans."
  - "docs/process-models.md (python docs/scripts/process_models.py) compares the schedulers on it."
seed: 2019
trials: 10
scenario:
  path: {type: circle, perimeter: 500.0}
  footprint: {type: camera-rectangle, along: 30.0, across: 17.32}
  points: {count: 6, sampler: whole-set}
  process: {type: ornstein-uhlenbeck, low: 0.0, high: 1.0, tau: 120.0, diffusion: 0.02, diffusion_length: 100.0}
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
