# @package _global_
# Figs. feasibleArea2 and paths_smart_heading: the paper's proposal, eq. e:reward
# (reward=apf_delta) with the smart initial heading, DDPG on absolute inputs -- pathrl's defaults until
# 2026-12-18 (experiment=previous_default), stated here so that the experiment reads as one command beside
# its baseline (paper_fig_feasible_static).
#   python -m pathrl.train experiment=paper_fig_feasible_delta seed=0 hydra.run.dir=logs/exp/delta_s0
#   python -m pathrl.figures feasible --static logs/exp/static_s0 --delta logs/exp/delta_s0
#   python -m pathrl.figures paths --run logs/exp/delta_s0         # -> docs/figures/paths_smart_heading.png
#   python -m pathrl.compare runs=logs/exp/delta_s0,logs/exp/delta_s1,logs/exp/delta_s2
defaults:
  - override /agent: ddpg    # the paper's DDPG on absolute inputs, as before 2026-12-18 (experiment=previous_default)
  - override /reward: apf_delta
env:
  num_envs: 64               # as measured: the agents before the seventh session (2026-12-18)
  smart_heading: true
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
