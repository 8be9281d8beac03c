# The proportional scheduler next to constant speed and the paper's knockdown, on the paper's circle.
name: proportional
description: Dwell shared in proportion to W_i (sensorsched-proportional) against constant speed and knockdown.
seed: 7
trials: 3
scenario:
  path: {type: circle, perimeter: 500.0}
  footprint: {type: camera-rectangle, along: 30.0, across: 17.32}
  points: {count: 6}
  process: {type: wiener, low: 0.0, high: 1.0}
  sensor: {rate: 1.0, V: 10.0}
  vehicle: {v_min: 0.1, v_max: 30.0}
schedulers:
  - {type: proportional, budget: 20.0, segments: 200}
  - {type: constant, segments: 200}
  - {type: knockdown, segments: 200}
objectives: [spectral-radius]
evaluation:
  duration: 600.0
  window: 150.0
  initial_positions: [0.0, 6.0, 12.0, 18.0, 24.0]
executor: serial
