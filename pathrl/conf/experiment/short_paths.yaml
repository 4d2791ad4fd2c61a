# @package _global_
# Beyond the paper: the default (eq. e:reward, smart heading, failure penalty) with the
# potential-based form of the difference terms, gamma N(P_{t+1}) - N(P_t) with gamma the
# critic's discount. With the paper's plain difference a discounted critic earns about
# (1 - gamma) w1 N a step for lingering near the goal, and the agents circle the goal before
# entering it (docs/results.md, "Why the paths are long").
#   python -m pathrl.train experiment=short_paths
# It also trains longer (the retraining stage's full budget, then a low-noise stage) and keeps,
# among the evaluated policies of about the best coverage, the one with the shortest paths.
# Measured (docs/results.md, "The fix for the loops"; docs/figures/compare_paths_short_paths.png): median
# path 1.046 x the exact optimum over 3 seeds, coverage >= 99.95 %, 5-6 minutes of training, with DDPG on
# absolute inputs and the collector, agents and cadence below.
#   python -m pathrl.compare run=logs/runs/<run>
defaults:
  - override /agent: ddpg    # the paper's DDPG
  - override /reward: apf_delta
reward:
  shaping_gamma: 0.99        # = agent.gamma
  w4: 0                      # no navigation potential
agent:
  features: absolute         # (x, y, heading, time) alone, the paper's inputs
training:
  frames_per_batch: 1024     # 64 gradient steps per 1024-frame collector batch
  updates_per_batch: 64
  until_coverage: null       # the stages alone end the run
  plateau_evals: null        # nor a plateau (training.plateau_evals)
  until_path_ratio: null
  stages:                    # longer than the default, and a third stage with little noise
    - {name: explore, frames: 600000, sigma_deg: 5.0, until_coverage: 98.0}
    - {name: retrain, frames: 600000, sigma_deg: 2.0}    # its whole budget: no until_coverage stop
    - {name: refine, frames: 400000, sigma_deg: 0.5}     # little noise (seed 0 kept a policy from this stage)
evaluation:
  every_frames: 32768        # a periodic evaluation every this many frames
  keep_best: coverage_then_steps   # between policies of about the same coverage, the shorter paths
env:
  num_envs: 64               # agents in the batched env
