# The paper's method next to constant speed on the paper's nominal configuration.
name: knockdown
description: >-
  Greedy Knockdown + robust LP (the paper's controller) and constant speed on the paper's 500 m circle
  with 6 random points (N = 6, V = 10, v_max = 30 m/s).
notes:
  - "Values the paper leaves open use the project defaults (docs/paper-notes): rate 1 Hz, v_min 0.1 m/s,
    initial covariance diag(V)."
  - "knockdown uses the corrected bound (gap: corrected) and the provably safe greedy end condition
    (max_depth: null); see docs/knockdown.md for the published conventions."
seed: 2019
trials: 10
scenario:
  path: {type: circle, perimeter: 500.0}
  footprint: {type: camera-rectangle, along: 30.0, across: 17.32}
  points: {count: 6, sampler: whole-set}
  process: {type: wiener, low: 0.0, high: 1.0}
  sensor: {rate: 1.0, V: 10.0}
  vehicle: {v_min: 0.1, v_max: 30.0}
schedulers:
  - {type: knockdown, segments: 200, lp: auto, solver: highs, gap: corrected, max_depth: null}
  - {type: constant, segments: 200}
objectives: [spectral-radius]
evaluation:
  method: simulate
  duration: 600.0
  window: 150.0
  initial_positions: [0.0, 6.0, 12.0, 18.0, 24.0]
  initial_covariance: V
executor: processes
