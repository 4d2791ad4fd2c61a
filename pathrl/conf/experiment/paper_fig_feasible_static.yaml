# @package _global_
# Figs. feasibleArea1 and path_no_heading (docs/figures/feasibleArea1_vs_2.png,
# docs/figures/path_no_heading.png): the paper's baseline, an agent trained with eq. e:reward2
# (reward=apf_static) and without the smart initial heading. Without it every start heads straight at
# the destination (eq. phi0a for every start, SPEC section 5). The failure penalty and scale of pathrl's
# default reward stay (experiment=paper_reward drops them: then add reward.collision_penalty=0
# reward.out_of_bounds_penalty=0 reward.scale=1). The settings below are those the figures were made with
# (docs/results.md, "The paper's baseline" and "The paper's figures").
#   python -m pathrl.train experiment=paper_fig_feasible_static seed=0 hydra.run.dir=logs/exp/static_s0
#   python -m pathrl.figures feasible --static logs/exp/static_s0 --delta logs/exp/pen_s0
#   python -m pathrl.figures paths --run logs/exp/static_s0        # -> docs/figures/path_no_heading.png
defaults:
  - override /agent: ddpg    # the paper's DDPG
  - override /reward: apf_static
env:
  num_envs: 64               # agents in the batched env
  smart_heading: false
  initial_heading: goal      # every start heads straight at the destination
agent:
  features: absolute         # (x, y, heading, time) alone, the paper's inputs
reward:
  shaping_gamma: null        # the paper's plain differences
  w4: 0                      # no navigation potential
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
