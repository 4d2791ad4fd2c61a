# @package _global_
# Beyond the paper: the default (eq. e:reward, smart heading, failure penalty) with the
# potential-based form of the difference terms, gamma N(P_{t+1}) - N(P_t) with gamma the
# critic's discount. With the paper's plain difference a discounted critic earns about
# (1 - gamma) w1 N a step for lingering near the goal, and the agents circle the goal before
# entering it (docs/results.md, "Why the paths are long").
#   python -m pathrl.train experiment=short_paths
# It also trains longer (the retraining stage's full budget, then a low-noise stage) and keeps,
# among the evaluated policies of about the best coverage, the one with the shortest paths.
# Measured (docs/results.md): median path 1.046 x the exact optimum over 3 seeds, coverage >= 99.95 %,
# 5-6 minutes of training.
#   python -m pathrl.compare run=logs/runs/<run>
defaults:
  - override /agent: ddpg    # as measured: DDPG on absolute inputs (the default before 2026-12-18)
  - override /reward: apf_delta
reward:
  shaping_gamma: 0.99        # = agent.gamma
  w4: 0
agent:
  features: absolute
training:
  frames_per_batch: 1024     # as measured: the collector and update ratio before the seventh session (2026-12-18)
  updates_per_batch: 64
  until_coverage: null       # as measured: the stages alone end the run (before 2026-12-18)
  until_path_ratio: null    # as measured: the coverage stop alone (before the sixth session, 2026-12-18)
  stages:                    # longer than the default, and a third stage with little noise
    - {name: explore, frames: 600000, sigma_deg: 5.0, until_coverage: 98.0}
    - {name: retrain, frames: 600000, sigma_deg: 2.0}    # its whole budget: no until_coverage stop
    - {name: refine, frames: 400000, sigma_deg: 0.5}     # little noise (seed 0 kept a policy from this stage)
evaluation:
  every_frames: 32768        # as measured: the cadence before 2026-12-18
  keep_best: coverage_then_steps   # between policies of about the same coverage, the shorter paths
env:
  num_envs: 64               # as measured: the agents before the seventh session (2026-12-18)
