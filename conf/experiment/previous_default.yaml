# @package _global_
# The default of pathrl before 2026-12-18: DDPG on absolute inputs, the paper's plain APF differences
# (no shaping, no navigation potential), the best policy kept by coverage alone. Every result in
# docs/results.md measured before that date was made with it (its sections say so).
#   python -m pathrl.train experiment=previous_default
defaults:
  - override /agent: ddpg
agent:
  features: absolute
reward:
  shaping_gamma: null
  w4: 0
evaluation:
  keep_best: coverage
