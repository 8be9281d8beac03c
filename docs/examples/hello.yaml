name: hello
description: The hello plugin's components in one experiment.
seed: 1
scenario:
  path: {type: stadium, straight: 150.0, radius: 40.0}
  footprint: {type: ellipse, along: 15.0, across: 9.0}
  points: {count: 5, sampler: sequential}
  process: {type: hotspot, center: [75.0, 0.0], width: 60.0}
  vehicle: {v_min: 0.5, v_max: 20.0}
schedulers:
  - {type: slow-in-regions, speed: 4.0, segments: 100}
  - {type: constant, segments: 100}
objectives: [mean-variance, spectral-radius]
evaluation: {duration: 600.0, window: 200.0, initial_positions: [0.0, 10.0]}
