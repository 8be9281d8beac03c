# Plan for each objective, evaluate under each: a 3 x 3 table (planning x evaluation objective) per scheduler.
# The scenario and evaluation are those of constant.yaml; this spec states only what differs.
extends: constant.yaml
name: compare-objectives
description: >-
  One paper-like scenario (500 m circle, 6 random points, 30 m x 17.32 m footprint) planned by each
  scheduler for each of spectral radius, trace and log-det, and every schedule evaluated under all three
  with the time-domain evaluator. The summary's rows (plan_objective x objective) form a 3 x 3 table per
  scheduler; constant speed ignores the planning objective, so its three rows per evaluation objective agree.
notes:
  - "Values the paper leaves open use the project defaults (docs/paper-notes): rate 1 Hz, v_min 0.1 m/s,
    initial covariance diag(V)."
  - "log-det is the natural log of the determinant; knockdown's greedy then adds the observation that
    lowers the objective of the worst-case peaks the most."
trials: 6
schedulers:
  - {type: constant, segments: 200}
  - {type: knockdown, segments: 200}
objectives: [spectral-radius, trace, log-det]
evaluation:
  objectives: [spectral-radius, trace, log-det]
