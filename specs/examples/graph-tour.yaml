# A patrol on a small road network: the closed walk through four given sites in travelling-salesman order.
name: graph-tour
description: >-
  A tour on a 7-node road network (networkx TSP approximation over the sites gate, depot, shed and pond,
  joined by shortest paths), flown with a forward-looking range-bearing sensor, 6 points placed along the
  tour (arc positions in m from the gate).
notes:
  - "Tour: gate, lab, depot, yard, shed, tower, pond (709.7 m)."
  - "The graph: nodes with planar coordinates (m); an edge without a weight weighs its Euclidean length."
  - "Values the paper leaves open use the project defaults (docs/paper-notes): rate 1 Hz, v_min 0.1 m/s,
    initial covariance diag(V)."
seed: 8
trials: 4
scenario:
  path:
    type: graph-tour
    nodes:
      gate: [0.0, 0.0]
      lab: [120.0, 0.0]
      depot: [240.0, 0.0]
      yard: [240.0, 90.0]
      tower: [120.0, 90.0]
      pond: [0.0, 90.0]
      shed: [180.0, 150.0]
    edges:
      - [gate, lab]
      - [lab, depot]
      - [depot, yard]
      - [yard, tower]
      - [tower, pond]
      - [pond, gate]
      - [lab, tower]
      - [yard, shed]
      - [shed, tower]
    visit: [gate, depot, shed, pond]
    method: christofides
  footprint: {type: range-bearing, range: 25.0, half_bearing_deg: 60.0}
  # Placed where each point has one sensing interval: just after a corner a forward-looking sensor can
  # lose a point and see it again (two intervals), which knockdown refuses.
  points:
    explicit: [{position: 60.0}, {position: 180.0}, {position: 285.0}, {position: 390.0}, {position: 520.0},
               {position: 665.0}]
  process: {type: wiener, low: 0.0, high: 1.0}
  sensor: {rate: 1.0, V: 10.0}
  vehicle: {v_min: 0.1, v_max: 15.0}
schedulers:
  - {type: constant, segments: 240}
  - {type: knockdown, segments: 240}
objectives: [spectral-radius]
evaluation:
  method: simulate
  duration: 900.0
  window: 300.0
  initial_positions: [0.0, 5.0, 10.0, 15.0]
executor: processes
