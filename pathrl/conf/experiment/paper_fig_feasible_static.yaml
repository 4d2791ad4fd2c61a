# @package _global_
# Figs. feasibleArea1 and path_no_heading: the paper's baseline, an agent trained with
# eq. e:reward2 (reward=apf_static) and without the smart initial heading. Without it every
# start heads straight at the destination (eq. phi0a for every start, SPEC section 5).
# The failure penalty and scale of pathrl's default reward stay (experiment=paper_reward
# drops them: then add reward.collision_penalty=0 reward.out_of_bounds_penalty=0 reward.scale=1).
#   python -m pathrl.train experiment=paper_fig_feasible_static seed=0 hydra.run.dir=logs/exp/static_s0
#   python -m pathrl.figures feasible --static logs/exp/static_s0 --delta logs/exp/pen_s0
#   python -m pathrl.figures paths --run logs/exp/static_s0        # -> docs/figures/path_no_heading.png
defaults:
  - override /agent: ddpg    # the paper's DDPG on absolute inputs, as before 2026-12-18 (experiment=previous_default)
  - override /reward: apf_static
env:
  num_envs: 64               # as measured: the agents before the seventh session (2026-12-18)
  smart_heading: false
  initial_heading: goal
agent:
  features: absolute
reward:
  shaping_gamma: null        # the paper's plain differences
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
