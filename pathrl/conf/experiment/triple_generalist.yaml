# @package _global_
# A generalist on the three-zone scenario (not in the paper): random starts over the whole
# square [-500, 500]^2, one agent that plans from anywhere.
#   python -m pathrl.train experiment=triple_generalist
#   python -m pathrl.train -m experiment=triple_generalist seed=0,1,2
# Beyond the paper (measured in docs/results.md, three zones): reward.w2 = 30 instead of eq. e:reward1's
# 120 (its static repulsion makes every path past a zone expensive); failure penalty 1000 and
# scale 0.01 are pathrl's defaults (reward/apf_multi.yaml). The settings below are those of its results
# (docs/results.md, "The specialised agent and the generalist"; docs/figures/triple_generalist.png):
# the paper's DDPG on absolute inputs, 64 agents, 64 updates per 1024 frames, the paper's two stages.
defaults:
  - override /agent: ddpg    # the paper's DDPG
  - override /scenario: triple
  - override /reward: apf_multi
reward:
  w2: 30                     # repulsion from each zone
training:
  frames_per_batch: 1024     # 64 gradient steps per 1024-frame collector batch
  updates_per_batch: 64
  stages:                    # explore at 5 deg until 98 % on the coarse grid, then retrain at 2 deg
    - {name: explore, frames: 600000, sigma_deg: 5.0, until_coverage: 98.0}
    - {name: retrain, frames: 400000, sigma_deg: 2.0, until_coverage: 100.0}
  until_coverage: null       # the stages alone end the run
  until_path_ratio: null
  max_minutes: 20            # wall-clock cap on training, minutes
agent:
  features: absolute         # (x, y, heading, time) alone, the paper's inputs
evaluation:
  every_frames: 32768        # a periodic evaluation every this many frames
  keep_best: coverage        # keep the evaluated policy of the highest coverage
env:
  num_envs: 64               # agents in the batched env
