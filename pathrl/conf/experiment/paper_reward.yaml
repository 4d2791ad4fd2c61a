# @package _global_
# The paper's rewards exactly as printed: no terminal terms, no scaling, the paper's DDPG on absolute
# inputs. The training settings below are those of its results in docs/results.md ("The default run",
# "The redesign changed no result") and of the fingerprint in tests/test_fingerprint.py.
#   python -m pathrl.train experiment=paper_reward
#   python -m pathrl.train experiment=paper_reward reward=apf_static env.smart_heading=false
defaults:
  - override /agent: ddpg    # the paper's DDPG
reward:
  shaping_gamma: null        # the paper's plain differences
  w4: 0                      # no navigation potential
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
