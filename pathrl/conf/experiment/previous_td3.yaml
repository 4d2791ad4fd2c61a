# @package _global_
# The default of the sixth session (2026-12-18): TD3 on the relative and nearness inputs, the path rule, with
# the collector, update ratio, stages and learning settings it had before the third speed study made trial 38's
# the default (seventh session; docs/results.md, "The third speed study"). The sixth session's default results
# reproduce with it (an earlier session's also need that session's pins: the top of docs/results.md).
#   python -m pathrl.train experiment=previous_td3 seed=1200
agent:
  batch_size: 256
  actor_lr: 1.0e-3
  critic_lr: 1.0e-3
  tau: 0.005
env:
  num_envs: 64
training:
  frames_per_batch: 1024
  updates_per_batch: 64
  stages:
    - {name: explore, frames: 600000, sigma_deg: 5.0, until_coverage: 98.0}
    - {name: retrain, frames: 400000, sigma_deg: 2.0, until_coverage: 100.0}
