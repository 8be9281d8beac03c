# Plan for each objective, evaluate under each: a 3 x 3 table (planning x evaluation objective) per scheduler.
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
seed: 2019
trials: 6
scenario:
  path: {type: circle, perimeter: 500.0}
  footprint: {type: camera-rectangle, along: 30.0, across: 17.32}
  points: {count: 6, sampler: whole-set}
  process: {type: wiener, low: 0.0, high: 1.0}
  sensor: {rate: 1.0, V: 10.0}
  vehicle: {v_min: 0.1, v_max: 30.0}
schedulers:
  - {type: constant, segments: 200}
  - {type: knockdown, segments: 200}
objectives: [spectral-radius, trace, log-det]
evaluation:
  method: simulate
  duration: 600.0
  window: 150.0
  initial_positions: [0.0, 6.0, 12.0, 18.0, 24.0]
  objectives: [spectral-radius, trace, log-det]
executor: processes
