# Every built-in scheduler on the paper's nominal scenario, all three objectives, both evaluators.
# The scenario is that of constant.yaml; this spec states only what differs.
extends: constant.yaml
name: baselines
description: >-
  constant, first-order (Smith et al. with Eq. 20 read as c_i = T_0 W_i f_s), knockdown (the paper) and
  periodic-riccati (local search on the exact steady state) on the paper's 500 m circle with 6 random
  points (N = 6, V = 10, v_max = 30 m/s), evaluated in the time domain and exactly (lifted DARE).
notes:
  - "Values the paper leaves open use the project defaults (docs/paper-notes): rate 1 Hz, v_min 0.1 m/s,
    initial covariance diag(V)."
  - "constant and first-order do not depend on the objective: they are planned once (objectives:
    [spectral-radius]) and evaluated on all three. knockdown and periodic-riccati plan for each objective."
  - "The exact evaluator pads a schedule whose T * rate is not whole to the next whole number of sampling
    periods (column padded); its row has no initial position and gives the worst case over every
    sampling phase. See docs/baselines.md."
schedulers:
  - {type: constant, segments: 200, objectives: [spectral-radius]}
  - {type: first-order, segments: 200, form: corrected, noise: W, objectives: [spectral-radius]}
  - {type: knockdown, segments: 200, lp: auto, solver: highs, gap: corrected, max_depth: null}
  - {type: periodic-riccati, segments: 200, lp: auto, solver: highs}
objectives: [spectral-radius, trace, log-det]
evaluation:
  method: [simulate, exact]
