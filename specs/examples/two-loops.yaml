# Two different closed paths that share points of interest, each flown by its own vehicle.
name: two-loops
description: >-
  A 500 m circle about the origin and a 160 m x 120 m rectangle to its right, crossing it at (52.3, +-60);
  one vehicle on each. Eight points of interest: three seen from the circle only, three from the
  rectangle only, two at the crossings, seen from both. One sampling clock and one estimate for the
  team. Each single-vehicle scheduler plans every vehicle on the points it sees (flown independently);
  coordinated chooses the dwell counts and the relative start together against the team's exact
  spectral radius.
notes:
  - "Values the paper leaves open use the project defaults: rate 1 Hz, v_min 0.1 m/s, initial covariance diag(V)."
  - "docs/teams.md (python docs/scripts/teams.py) reports what coordination wins here."
seed: 7
trials: 5
scenario:
  path: {type: circle, perimeter: 500.0}
  footprint: {type: camera-rectangle, along: 30.0, across: 17.32}
  vehicles:
    - {}
    - {path: {type: polygon, waypoints: [[40.0, -60.0], [200.0, -60.0], [200.0, 60.0], [40.0, 60.0]]}}
  points:
    explicit:
      - {xy: [-39.79, 68.92]}
      - {xy: [-74.78, -27.22]}
      - {xy: [0.0, -79.58]}
      - {xy: [200.0, 0.0]}
      - {xy: [150.0, 60.0]}
      - {xy: [120.0, -60.0]}
      - {xy: [52.33, 59.95]}
      - {xy: [52.33, -59.95]}
  process: {type: wiener, low: 0.0, high: 1.0}
  sensor: {rate: 1.0, V: 10.0}
  vehicle: {v_min: 0.1, v_max: 30.0}
  overlap: allow
schedulers:
  - {type: constant, segments: 200}
  - {type: knockdown, segments: 200}
  - {type: periodic-riccati, segments: 200}
  - {type: coordinated, segments: 200}
objectives: [spectral-radius]
evaluation:
  method: [simulate, exact]
  duration: 1200.0
  window: 300.0
  initial_positions: [0.0, 10.0, 20.0]
  initial_covariance: V
