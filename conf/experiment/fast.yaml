# @package _global_
# The speed study's trial 17 (study speed_td3_until, 2026-12-18; docs/results.md, "The speed study on the new
# default"): the default's TD3, inputs, reward and stop at 99.5 %, with smaller batches, half the updates a
# frame and twice the agents. Measured on 8 fresh seeds (600-604, 700-702) beside the default's runs (same
# machine and day): training median 41 s (13-81 s) against 67 s, coverage 99.71-99.99 % (>= 99.5 % on 8 of 8),
# median path 1.009-1.031 x the optimum (<= 1.02 on 6 of 8; the default: 7 of 8). Faster, the paths a little
# longer: not the default (chosen after the study's best, trial 18, failed on 600-604).
#   python -m pathrl.train experiment=fast
agent:
  near_scale: 0                 # as measured (before agent.near_scale, 2026-12-18 sixth session)
  batch_size: 128
  actor_lr: 0.0019709695127138973
  critic_lr: 0.0014235595588063818
  tau: 0.0059917127210294165
env:
  num_envs: 128
evaluation:
  keep_best: coverage_then_steps  # as measured (before the sixth session, 2026-12-18)
training:
  frames_per_batch: 512
  updates_per_batch: 16         # one update per 32 frames (the default: one per 16)
  stages:
    - {name: explore, frames: 600000, sigma_deg: 5.852490021561212, until_coverage: 91.14012602475304}
    - {name: retrain, frames: 400000, sigma_deg: 3.100065896431264, until_coverage: 99.75675686043469}
  until_coverage: 99.5          # as measured: the whole training ends at 99.5 % (the default's stop until 2026-12-18)
  until_path_ratio: null        # as measured: the coverage stop alone (before the sixth session, 2026-12-18)
