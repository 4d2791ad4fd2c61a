# @package _global_
# The speed study's trial 17 (study speed_td3_until, 2026-12-18; docs/results.md, "The speed study on the new
# default"): the default's TD3, inputs, reward and path rule, with smaller batches, half the updates a frame, twice
# the agents, and the whole training ending at 99.5 % (issue 15's level) instead of a full coarse grid.
# Since the sixth session (2026-12-18) on the default's nearness inputs and path rule: on 15 fresh seeds
# (1400-1404, 1500-1509; docs/results.md, "Nearness inputs") training median 30 s (6-57 s), coverage >= 99.5 % on
# 15 and >= 99.9 % on 12, median path <= 1.02 on 14 (the default: 99.9 % and 1.02 on all its fresh seeds, median
# 61 s); one at a time on 1600-1604: training 17-43 s (median 28), the command 43-74 s. Faster, less sure of the
# last 0.4 % of coverage: not the default. Since the seventh session the default itself is faster (the third speed
# study's trial 38: training median 18 s on fresh 1900-1904, docs/results.md, "The third speed study"); on the
# machine of 2026-12-20 this overlay trained in 6.1-12.7 s (median 8.1) on 2100-2104 against the default's median
# 7.0 (faster on 2 of 5; docs/results.md, "Ten more fresh seeds on the machine of 2026-12-20"): no faster than the
# default any more, kept as measured for its results. As measured before the sixth session
# (8 fresh seeds, training median 41 s): add agent.near_scale=0 training.until_path_ratio=null
# evaluation.keep_best=coverage_then_steps.
#   python -m pathrl.train experiment=fast
agent:
  batch_size: 128
  actor_lr: 0.0019709695127138973
  critic_lr: 0.0014235595588063818
  tau: 0.0059917127210294165
env:
  num_envs: 128
training:
  frames_per_batch: 512
  updates_per_batch: 16         # one update per 32 frames (the default since the seventh session: one per 64)
  stages:
    - {name: explore, frames: 600000, sigma_deg: 5.852490021561212, until_coverage: 91.14012602475304}
    - {name: retrain, frames: 400000, sigma_deg: 3.100065896431264, until_coverage: 99.75675686043469}
  until_coverage: 99.5          # the whole training ends at 99.5 % (issue 15's level; the default waits for a full coarse grid)
