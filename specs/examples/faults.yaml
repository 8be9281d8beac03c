# Faults and feedback: lost samples, outages and speed errors on the paper's nominal scenario, fixed
# schedules with and without margins against a closed-loop policy.
# The scenario is that of constant.yaml; this spec states only what differs.
extends: constant.yaml
name: faults
description: >-
  The paper's nominal scenario (N = 6 on the 500 m circle, V = 10, v_max = 30 m/s), every schedule flown
  in the time domain under seven fault models, 50 Monte-Carlo draws each: no fault (dropout p = 0), each
  sample lost with probability 0.05 and 0.2, random sensor outages (0.01 per second, 10 s on average), one
  60 s outage at the start of the steady-state window (450-510 s), a gust of 10 % of the commanded speed
  (correlation time 60 s) and a steady 10 % headwind.
  Schedulers: constant, first-order and knockdown (each with no margin and a margin of one sample per
  pass), periodic-riccati and the closed-loop threshold-policy.
notes:
  - "Values the paper leaves open use the project defaults (docs/paper-notes): rate 1 Hz, v_min 0.1 m/s, initial covariance diag(V)."
  - "Every fault draw is seeded from the trial (common random numbers: all schedules of a trial meet the same lost frames and gusts); trials.jsonl stores each run's lost instants and realised trajectory, so verify re-computes every row without the generator."
  - "knockdown margin 1 dwells one sample more per point and bounds as if one sample per pass were lost; its bound column is that bound. first-order margin 1 spends one sampling period more in every region (no bound)."
  - "docs/faults.md (python docs/scripts/faults.py) tabulates the mean, 95th percentile and share above the bound per fault."
trials: 6
schedulers:
  - {type: constant, segments: 200}
  - {type: first-order, segments: 200}
  - {type: first-order, segments: 200, margin: 1.0, label: first-order-m1}
  - {type: knockdown, segments: 200}
  - {type: knockdown, segments: 200, margin: 1, label: knockdown-m1}
  - {type: periodic-riccati, segments: 200}
  - {type: threshold-policy, segments: 200}
objectives: [spectral-radius]
evaluation:
  method: simulate
  duration: 600.0
  window: 150.0
  initial_positions: [0.0]
  initial_covariance: V
  repeats: 50
  faults:
    - {type: dropout, p: 0.0}
    - {type: dropout, p: 0.05}
    - {type: dropout, p: 0.2}
    - {type: outage, rate: 0.01, mean: 10.0}
    - {type: outage, intervals: [[450.0, 510.0]], label: "outage 450-510 s"}
    - {type: speed-error, gust: 0.1, correlation_time: 60.0, hold: 10.0, label: "gust 10%"}
    - {type: speed-error, bias: -0.1, gust: 0.0, label: "headwind 10%"}
