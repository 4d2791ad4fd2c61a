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
# The failure penalty (1000) and scale (0.01) are pathrl's defaults (conf/reward/apf_multi.yaml).
defaults:
  - override /agent: ddpg    # the paper's DDPG on absolute inputs, as before 2026-12-18 (experiment=previous_default)
  - override /scenario: triple
  - override /reward: apf_multi
scenario:
  start: [400, 400]
  start_spread: 100          # starts drawn uniformly within +/- 100 of (400, 400), as the paper
reward:
  w2: 30
env:
  num_envs: 64               # as measured: the agents before the seventh session (2026-12-18)
  start_mix: 0.8
evaluation:
  every_frames: 32768        # as measured: the cadence before 2026-12-18
  keep_best: start
training:
  frames_per_batch: 1024     # as measured: the collector and update ratio before the seventh session (2026-12-18)
  updates_per_batch: 64
  stages:                    # as measured: the stages before the seventh session (2026-12-18)
    - {name: explore, frames: 600000, sigma_deg: 5.0, until_coverage: 98.0}
    - {name: retrain, frames: 400000, sigma_deg: 2.0, until_coverage: 100.0}
  until_coverage: null       # as measured: the stages alone end the run (before 2026-12-18)
  until_path_ratio: null    # as measured: the coverage stop alone (before the sixth session, 2026-12-18)
  max_minutes: 8
agent:
  features: absolute
