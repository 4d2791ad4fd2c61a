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
  frames_per_batch: 1024     # as measured: the collector and update ratio before the seventh session (2026-12-18)
  updates_per_batch: 64
  stages:                    # as measured: the stages before the seventh session (2026-12-18)
    - {name: explore, frames: 600000, sigma_deg: 5.0, until_coverage: 98.0}
    - {name: retrain, frames: 400000, sigma_deg: 2.0, until_coverage: 100.0}
  until_coverage: null       # as measured: the stages alone end the run (before 2026-12-18)
  until_path_ratio: null    # as measured: the coverage stop alone (before the sixth session, 2026-12-18)
env:
  num_envs: 64               # as measured: the agents before the seventh session (2026-12-18)
