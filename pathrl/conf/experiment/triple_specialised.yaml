# @package _global_
# The paper's specialised three-zone agent (section 4, Fig. training4): starts near (400, 400),
# the path through the 57-unit passage between the zones at (0, 0) and (200, -400) to (-200, -400).
#   python -m pathrl.train experiment=triple_specialised
#   python -m pathrl.train -m experiment=triple_specialised seed=0,1,2
# Beyond the paper (each measured in docs/results.md, three zones; the paper as printed: experiment=triple_paper):
#   reward.w2 = 30 instead of 120: eq. e:reward1's repulsion is static (paid on every step near a
#     zone), and with w2 = 120 the path through the passage scores worse than leaving the world;
#   env.start_mix = 0.8: 80 % of the training starts are drawn over the whole start square, so the
#     critic learns the value near the goal early (with 0 the agent leaves the world; with 0.5 it
#     went through the passage on 2 seeds of 3, with 0.8 on 3 of 3);
#   evaluation.keep_best = start: keep the evaluated policy whose path from (400, 400) reaches the goal
#     in the fewest steps (the passage is ~106 steps, around the lower-right zone ~170), then coverage.
# The failure penalty (1000) and scale (0.01) are pathrl's defaults (reward/apf_multi.yaml). The settings
# below are those of its results (docs/results.md, "The specialised agent and the generalist";
# docs/figures/training4.png): the paper's DDPG on absolute inputs, 64 agents, 64 updates per 1024 frames,
# the paper's two stages.
defaults:
  - override /agent: ddpg    # the paper's DDPG
  - override /scenario: triple
  - override /reward: apf_multi
scenario:
  start: [400, 400]
  start_spread: 100          # starts drawn uniformly within +/- 100 of (400, 400), as the paper
reward:
  w2: 30                     # repulsion from each zone
env:
  num_envs: 64               # agents in the batched env
  start_mix: 0.8             # the share of training starts drawn over the whole start square
evaluation:
  every_frames: 32768        # a periodic evaluation every this many frames
  keep_best: start           # the fewest steps from scenario.start, then coverage
training:
  frames_per_batch: 1024     # 64 gradient steps per 1024-frame collector batch
  updates_per_batch: 64
  stages:                    # explore at 5 deg until 98 % on the coarse grid, then retrain at 2 deg
    - {name: explore, frames: 600000, sigma_deg: 5.0, until_coverage: 98.0}
    - {name: retrain, frames: 400000, sigma_deg: 2.0, until_coverage: 100.0}
  until_coverage: null       # the stages alone end the run
  plateau_evals: null        # nor a plateau (training.plateau_evals)
  until_path_ratio: null
  max_minutes: 8             # wall-clock cap on training, minutes
agent:
  features: absolute         # (x, y, heading, time) alone, the paper's inputs
