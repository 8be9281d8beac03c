# A drone team's field survey: a lawnmower route read from GeoJSON, 20 ground sensors, 1 to 3 drones.
name: field-team
description: >-
  A closed lawnmower route of 1780 m over a field (specs/examples/data/lawnmower.geojson, WGS 84: four
  340 m lanes 60 m apart and a return leg), 20 ground sensors near the lanes (the file's Point features,
  three with their own V = 25), points that forget (Ornstein-Uhlenbeck, time constant 300 s, W_i ~
  U[0, 1]), drones with v_max = 15 m/s, v_min = 0.5 m/s and a_max = 3 m/s^2, a 30 m x 17.32 m camera at
  1 Hz, and a team of 1, 2 or 3 drones sharing one estimate. Every scheduler plans for the trace; the
  trace and the log-det are evaluated in the time domain (fault-free, and with each sample lost with probability 0.1)
  and exactly (the worst case over the sampling phase).
notes:
  - "The problem of issue 23 (a real team's experiment): benchmarks/run.py --only field-team times it."
  - "Values the paper leaves open use the project defaults (docs/paper-notes): initial covariance diag(V)."
  - "Dropout draws are seeded from the trial (common random numbers across schedules)."
seed: 23
trials: 5
scenario:
  path: {type: geojson, file: data/lawnmower.geojson, feature: lawnmower}
  footprint: {type: camera-rectangle, along: 30.0, across: 17.32}
  points: {from_path: true}
  process: {type: ornstein-uhlenbeck, low: 0.0, high: 1.0, tau: 300.0}
  sensor: {rate: 1.0, V: 10.0}
  vehicle: {v_min: 0.5, v_max: 15.0, a_max: 3.0}
  team: {count: 1}
schedulers:
  - {type: constant, segments: 356}
  - {type: knockdown, segments: 356}
  - {type: coordinated, segments: 356}
  - {type: periodic-riccati, segments: 356}
objectives: [trace]
evaluation:
  method: [simulate, exact]
  duration: 1800.0
  window: 600.0
  initial_positions: [0.0]
  initial_covariance: V
  objectives: [trace, log-det]
  faults:
    - {type: dropout, p: 0.1}
sweep:
  team.count: [1, 2, 3]
