# @package _global_
# The paper's rewards exactly as printed: no terminal terms, no scaling.
#   python -m pathrl.train experiment=paper_reward
#   python -m pathrl.train experiment=paper_reward reward=apf_static env.smart_heading=false
defaults:
  - override /agent: ddpg    # the paper's DDPG on absolute inputs, as before 2026-12-18 (experiment=previous_default)
reward:
  shaping_gamma: null        # the paper's plain differences
  w4: 0
  goal_bonus: 0
  collision_penalty: 0
  out_of_bounds_penalty: 0
  timeout_penalty: 0
  scale: 1.0
agent:
  features: absolute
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
