# @package _global_
# Figs. feasibleArea2 and paths_smart_heading: the paper's proposal, eq. e:reward
# (reward=apf_delta) with the smart initial heading -- pathrl's defaults, stated here so
# that the experiment reads as one command beside its baseline (paper_fig_feasible_static).
#   python -m pathrl.train experiment=paper_fig_feasible_delta seed=0 hydra.run.dir=logs/exp/delta_s0
#   python -m pathrl.figures feasible --static logs/exp/static_s0 --delta logs/exp/delta_s0
#   python -m pathrl.figures paths --run logs/exp/delta_s0         # -> docs/figures/paths_smart_heading.png
#   python -m pathrl.compare runs=logs/exp/delta_s0,logs/exp/delta_s1,logs/exp/delta_s2
defaults:
  - override /reward: apf_delta
env:
  smart_heading: true
