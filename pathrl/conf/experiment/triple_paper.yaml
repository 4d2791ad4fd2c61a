# @package _global_
# The paper's three-zone experiment (section 4) exactly as printed: the specialised agent
# from (400, 400), eq. e:reward1 with its weights (w2 = 120, S = 40000 I) and no terminal
# terms, no scaling. It does not learn the path through the passage (docs/results.md, three zones):
# under eq. e:reward1 that path scores worse than leaving the world. The settings below are those of
# its results (docs/results.md, "Which mechanisms matter"): the paper's DDPG on absolute inputs, 64 agents,
# 64 updates per 1024 frames, the paper's two stages.
#   python -m pathrl.train experiment=triple_paper
defaults:
  - override /agent: ddpg    # the paper's DDPG
  - override /scenario: triple
  - override /reward: apf_multi
scenario:
  start: [400, 400]
  start_spread: 100          # starts drawn uniformly within +/- 100 of (400, 400)
reward:
  goal_bonus: 0
  collision_penalty: 0
  out_of_bounds_penalty: 0
  timeout_penalty: 0
  scale: 1.0
agent:
  features: absolute         # (x, y, heading, time) alone, the paper's inputs
evaluation:
  every_frames: 32768        # a periodic evaluation every this many frames
  keep_best: coverage        # keep the evaluated policy of the highest coverage
training:
  frames_per_batch: 1024     # 64 gradient steps per 1024-frame collector batch
  updates_per_batch: 64
  stages:                    # explore at 5 deg until 98 % on the coarse grid, then retrain at 2 deg
    - {name: explore, frames: 600000, sigma_deg: 5.0, until_coverage: 98.0}
    - {name: retrain, frames: 400000, sigma_deg: 2.0, until_coverage: 100.0}
  until_coverage: null       # the stages alone end the run
  plateau_evals: null        # nor a plateau (training.plateau_evals)
  until_path_ratio: null
env:
  num_envs: 64               # agents in the batched env
