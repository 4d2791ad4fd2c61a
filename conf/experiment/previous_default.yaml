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
  every_frames: 32768        # as measured: the cadence before 2026-12-18
  keep_best: coverage
training:
  until_coverage: null       # as measured: the stages alone end the run (before 2026-12-18)
  until_path_ratio: null    # as measured: the coverage stop alone (before the sixth session, 2026-12-18)
