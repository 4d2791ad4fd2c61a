# @package _global_
# A generalist on the three-zone scenario (not in the paper): random starts over the whole
# square [-500, 500]^2, one agent that plans from anywhere.
#   python -m pathrl.train experiment=triple_generalist
#   python -m pathrl.train -m experiment=triple_generalist seed=0,1,2
# Beyond the paper (measured in docs/results.md, three zones): reward.w2 = 30 instead of eq. e:reward1's
# 120 (its static repulsion makes every path past a zone expensive); failure penalty 1000 and
# scale 0.01 are pathrl's defaults (conf/reward/apf_multi.yaml).
defaults:
  - override /agent: ddpg    # the paper's DDPG on absolute inputs, as before 2026-12-18 (experiment=previous_default)
  - override /scenario: triple
  - override /reward: apf_multi
reward:
  w2: 30
training:
  frames_per_batch: 1024     # as measured: the collector and update ratio before the seventh session (2026-12-18)
  updates_per_batch: 64
  stages:                    # as measured: the stages before the seventh session (2026-12-18)
    - {name: explore, frames: 600000, sigma_deg: 5.0, until_coverage: 98.0}
    - {name: retrain, frames: 400000, sigma_deg: 2.0, until_coverage: 100.0}
  until_coverage: null       # as measured: the stages alone end the run (before 2026-12-18)
  until_path_ratio: null    # as measured: the coverage stop alone (before the sixth session, 2026-12-18)
  max_minutes: 20
agent:
  features: absolute
evaluation:
  every_frames: 32768        # as measured: the cadence before 2026-12-18
  keep_best: coverage
env:
  num_envs: 64               # as measured: the agents before the seventh session (2026-12-18)
