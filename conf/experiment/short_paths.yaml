# @package _global_
# Beyond the paper: the default (eq. e:reward, smart heading, failure penalty) with the
# potential-based form of the difference terms, gamma N(P_{t+1}) - N(P_t) with gamma the
# critic's discount. With the paper's plain difference a discounted critic earns about
# (1 - gamma) w1 N a step for lingering near the goal, and the agents circle the goal before
# entering it (docs/results.md, "Why the paths are long").
#   python -m pathrl.train experiment=short_paths
# It also trains longer (the retraining stage's full budget) and keeps, among the evaluated
# policies of about the best coverage, the one with the shortest paths.
#   python -m pathrl.compare run=logs/runs/<run>
defaults:
  - override /reward: apf_delta
reward:
  shaping_gamma: 0.99        # = agent.gamma
training:
  stages:                    # the retraining stage runs its whole budget (no until_coverage stop)
    - {name: explore, frames: 600000, sigma_deg: 5.0, until_coverage: 98.0}
    - {name: retrain, frames: 800000, sigma_deg: 2.0}
evaluation:
  keep_best: coverage_then_steps   # between policies of about the same coverage, the shorter paths
