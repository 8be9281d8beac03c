# The paper's method next to constant speed on the paper's nominal configuration.
# The scenario and evaluation are those of constant.yaml; this spec states only what differs.
extends: constant.yaml
name: knockdown
description: >-
  Greedy Knockdown + robust LP (the paper's controller) and constant speed on the paper's 500 m circle
  with 6 random points (N = 6, V = 10, v_max = 30 m/s).
notes:
  - "Values the paper leaves open use the project defaults (docs/paper-notes): rate 1 Hz, v_min 0.1 m/s,
    initial covariance diag(V)."
  - "knockdown uses the corrected bound (gap: corrected) and the provably safe greedy end condition
    (max_depth: null); see docs/knockdown.md for the published conventions."
schedulers:
  - {type: knockdown, segments: 200, lp: auto, solver: highs, gap: corrected, max_depth: null}
  - {type: constant, segments: 200}
