# Turns and jerk: the paper's circle and a rectangular route with sharp and with rounded corners, flown within
# lateral-acceleration and jerk limits.
name: turns
description: >-
  The paper's nominal scenario (N = 6, V = 10, v_max = 30 m/s, W_i ~ U[0, 1], a_max = 1 m/s^2) on three
  paths: the paper's 500 m circle (r = 79.6 m), a 200 m x 50 m rectangle (500 m) whose corners are flown as
  stop-and-turns, and the same rectangle with its corners rounded by arcs of 20 m radius (465.7 m). The vehicle's lateral-acceleration limit a_lat is swept over unlimited, 11.3, 5 and
  2 m/s^2 (30 m/s on the circle needs 11.3 m/s^2) and its jerk limit j_max over unlimited, 2 and 0.5 m/s^3.
  Every schedule is flown as the fastest trajectory below its plan, v_max and the turn caps
  sqrt(a_lat / kappa) within a_max, its speed changes S-curves under j_max; knockdown plans with the turns
  and the S-curves in its cycle-time model.
notes:
  - "Values the paper leaves open use the project defaults: rate 1 Hz, v_min 0.1 m/s, initial covariance diag(V)."
  - "A sharp corner of the rectangle is a stop-and-turn: with a_lat set the vehicle passes it at v_min (0.1 m/s), whatever a_lat; without a_lat it turns on the spot at speed. The rounded rectangle's arcs cap the speed at sqrt(20 a_lat)."
  - "docs/turns.md (python docs/scripts/turns.py) tabulates the medians, the bounds and cycle times."
seed: 2019
trials: 10
scenario:
  path: {type: circle, perimeter: 500.0}
  footprint: {type: camera-rectangle, along: 30.0, across: 17.32}
  points: {count: 6, sampler: whole-set}
  process: {type: wiener, low: 0.0, high: 1.0}
  sensor: {rate: 1.0, V: 10.0}
  vehicle: {v_min: 0.1, v_max: 30.0, a_max: 1.0}
schedulers:
  - {type: constant, segments: 200}
  - {type: first-order, segments: 200}
  - {type: knockdown, segments: 200}
  - {type: periodic-riccati, segments: 200}
objectives: [spectral-radius]
evaluation:
  method: [simulate, exact]
  duration: 900.0
  window: 300.0
  initial_positions: [0.0, 6.0, 12.0]
  initial_covariance: V
sweep:
  path:
    - {type: circle, perimeter: 500.0}
    - {type: polygon, waypoints: [[0.0, 0.0], [200.0, 0.0], [200.0, 50.0], [0.0, 50.0]]}
    - {type: polygon, waypoints: [[0.0, 0.0], [200.0, 0.0], [200.0, 50.0], [0.0, 50.0]], turn_radius: 20.0}
  vehicle.a_lat: [null, 11.3, 5.0, 2.0]
  vehicle.j_max: [null, 2.0, 0.5]
