# The scale benchmark's spec: nominal-like (the paper's circle, N = 6), constant and knockdown, the time
# domain from one initial position. `python benchmarks/run.py --only scale-1e4` runs it 10^4 times.
extends: ../specs/examples/constant.yaml
name: scale
trials: 1000
schedulers:
  - {type: constant, segments: 200}
  - {type: knockdown, segments: 200}
evaluation:
  initial_positions: [0.0]
