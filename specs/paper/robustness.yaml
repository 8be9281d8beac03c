# Sec. IV-B: range across 10 initial positions, N = 6, V = 10, v_max = 30 m/s, 500 trials
name: robustness
description: "Sec. IV-B: range across 10 initial positions, N = 6, V = 10, v_max = 30 m/s, 500 trials"
notes:
  - "Values the paper leaves open use the project defaults of the paper notes: sampling rate 1 Hz, v_min 0.1 m/s, initial covariance diag(V)."
  - "The footprint is 30 m along track by 17.32 m across (the paper's 45 and 30 degree fields of view at 15 m, read as half-angles), aligned with the direction of travel."
  - "Points: uniform in arc length on the 500 m circle, the whole set redrawn until no two sensing regions overlap; W_i ~ U[0, 1]; the same V for every point."
  - "Normalisation (Eq. 21) is against the knockdown bound of the same trial: sensorsched report DIR."
  - "Initial positions 0, 6, ..., 54 m (Table I lists the first five)."
seed: 2019
trials: 500
scenario:
  path: {type: circle, perimeter: 500.0}
  footprint: {type: camera-rectangle, along: 30.0, across: 17.32}
  points: {count: 6, sampler: whole-set}
  process: {type: wiener, low: 0.0, high: 1.0}
  sensor: {rate: 1.0, V: 10.0}
  vehicle: {v_min: 0.1, v_max: 30.0}
schedulers:
  - {type: first-order, segments: 200}
  - {type: knockdown, segments: 200}
objectives: [spectral-radius]
evaluation:
  method: simulate
  duration: 600.0
  window: 150.0
  initial_positions: [0.0, 6.0, 12.0, 18.0, 24.0, 30.0, 36.0, 42.0, 48.0, 54.0]
  initial_covariance: V
  series: false
