# Sec. IV-B: range across 10 initial positions, N = 6, V = 10, v_max = 30 m/s, 500 trials
name: robustness-published
description: "Sec. IV-B: range across 10 initial positions, N = 6, V = 10, v_max = 30 m/s, 500 trials"
notes:
  - "Published conventions of the authors' oldest public code (paper notes, 'What the published figures depend on'):"
  - "knockdown gap convention published-2019 with a fixed greedy depth of 6; the footprint translated but never rotated (orientation: axes);"
  - "first-order in the authors' LP form (its peak row is never positive, so the solver returns an arbitrary feasible vertex; CBC as the authors used);"
  - "initial covariance 100 W. Sampling rate 1 Hz and v_min 0.1 m/s as in the corrected specs."
  - "Initial positions 0, 6, ..., 54 m (Table I lists the first five)."
seed: 2019
trials: 500
scenario:
  path: {type: circle, perimeter: 500.0}
  footprint: {type: camera-rectangle, along: 30.0, across: 17.32, orientation: axes}
  points: {count: 6, sampler: whole-set}
  process: {type: wiener, low: 0.0, high: 1.0}
  sensor: {rate: 1.0, V: 10.0}
  vehicle: {v_min: 0.1, v_max: 30.0}
schedulers:
  - {type: first-order, segments: 200, form: published, solver: cbc}
  - {type: knockdown, segments: 200, gap: published-2019, max_depth: 6}
objectives: [spectral-radius]
evaluation:
  method: simulate
  duration: 600.0
  window: 150.0
  initial_positions: [0.0, 6.0, 12.0, 18.0, 24.0, 30.0, 36.0, 42.0, 48.0, 54.0]
  initial_covariance: {W: 100.0}
  series: false
