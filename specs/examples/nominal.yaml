# The paper's nominal comparison: constant, first-order and knockdown, N = 6, v_max = 30 m/s, V = 10
# The scenario is that of constant.yaml; this spec states only what differs.
extends: constant.yaml
name: nominal
description: "The paper's nominal comparison: constant, first-order and knockdown, N = 6, v_max = 30 m/s, V = 10"
notes:
  - "Values the paper leaves open use the project defaults of the paper notes: sampling rate 1 Hz, v_min 0.1 m/s, initial covariance diag(V)."
  - "The footprint is 30 m along track by 17.32 m across (the paper's 45 and 30 degree fields of view at 15 m, read as half-angles), aligned with the direction of travel."
  - "Points: uniform in arc length on the 500 m circle, the whole set redrawn until no two sensing regions overlap; W_i ~ U[0, 1]; the same V for every point."
  - "Normalisation (Eq. 21) is against the knockdown bound of the same trial: sensorsched report DIR."
  - "first-order equals constant here: every sensing region (30.2 m) is at least v_max / rate = 30 m long, so flying at v_max already samples each point once per pass and its LP has nothing to slow down for (docs/baselines.md)."
trials: 20
schedulers:
  - {type: constant, segments: 200}
  - {type: first-order, segments: 200}
  - {type: knockdown, segments: 200}
evaluation:
  initial_positions: [0.0, 6.0, 12.0]
