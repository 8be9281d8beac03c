# Teams on the paper's circle: 12 points, K = 1, 2, 3, 4 identical vehicles, every scheduler.
name: team
description: >-
  The paper's 500 m circle with 12 random points (V = 10, W_i ~ U[0, 1], v_max = 30 m/s), flown by K = 1,
  2, 3 and 4 identical vehicles sharing one sampling clock and one estimate. Single-vehicle schedulers
  plan for one vehicle and the team flies that plan T / K apart; knockdown plans the team itself with the
  pass period T / K; coordinated searches the dwell counts and the starts together. How the spectral
  radius falls with K, and whether coordination beats splitting the work.
notes:
  - "Values the paper leaves open use the project defaults: rate 1 Hz, v_min 0.1 m/s, initial covariance diag(V)."
  - "docs/teams.md (python docs/scripts/teams.py) tabulates the value against K and the cost per vehicle."
  - "One initial position: a run from theta0 puts the lead vehicle at theta0 and every other vehicle where the plan
    puts it relative to the lead in time (evaluation.team_start: formation, the default), so each run is the plan
    at one sampling phase; the exact rows are the worst case over the team's common sampling phase."
  - "12 regions of 30 m take 72 % of the loop: the points are placed one at a time (sampler: sequential),
    and some draws leave no room for the last point; seed 2021 is the first from 2019 whose 10 trials all fit."
seed: 2021
trials: 10
scenario:
  path: {type: circle, perimeter: 500.0}
  footprint: {type: camera-rectangle, along: 30.0, across: 17.32}
  points: {count: 12, sampler: sequential}
  process: {type: wiener, low: 0.0, high: 1.0}
  sensor: {rate: 1.0, V: 10.0}
  vehicle: {v_min: 0.1, v_max: 30.0}
  team: {count: 1}
schedulers:
  - {type: constant, segments: 200}
  - {type: first-order, segments: 200}
  - {type: knockdown, segments: 200}
  - {type: periodic-riccati, segments: 200}
  - {type: coordinated, segments: 200}
objectives: [spectral-radius]
evaluation:
  method: [simulate, exact]
  duration: 600.0
  window: 150.0
  initial_positions: [0.0]
  initial_covariance: V
sweep:
  team.count: [1, 2, 3, 4]
