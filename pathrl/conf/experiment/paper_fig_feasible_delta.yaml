# @package _global_
# Figs. feasibleArea2 and paths_smart_heading (docs/figures/feasibleArea1_vs_2.png,
# docs/figures/paths_smart_heading.png): the paper's proposal, eq. e:reward (reward=apf_delta) with the
# smart initial heading, the paper's DDPG on absolute inputs, beside its baseline paper_fig_feasible_static.
# The settings below are those the figures were made with (docs/results.md, "The paper's figures").
#   python -m pathrl.train experiment=paper_fig_feasible_delta seed=0 hydra.run.dir=logs/exp/delta_s0
#   python -m pathrl.figures feasible --static logs/exp/static_s0 --delta logs/exp/delta_s0
#   python -m pathrl.figures paths --run logs/exp/delta_s0         # -> docs/figures/paths_smart_heading.png
#   python -m pathrl.compare runs=logs/exp/delta_s0,logs/exp/delta_s1,logs/exp/delta_s2
defaults:
  - override /agent: ddpg    # the paper's DDPG
  - override /reward: apf_delta
env:
  num_envs: 64               # agents in the batched env
  smart_heading: true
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
