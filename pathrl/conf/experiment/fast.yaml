# @package _global_
# The speed study's trial 17 (search/speed.yaml, study_name=speed_td3_until): the default's TD3, inputs, reward
# and path rule, with twice the default's updates a frame (16 per 512-frame batch), the trial's learning rates,
# tau, sigmas and stage stops, and the whole training ending at 99.5 % on the coarse grid instead of a full grid.
# Measured (docs/results.md, "The speed study on the new default"): on 15 fresh seeds (1400-1404, 1500-1509)
# training median 30 s (6-57 s), coverage >= 99.5 % on 15 and >= 99.9 % on 12, median path <= 1.02 on 14;
# on 2100-2104 one at a time, training 6.1-12.7 s (median 8.1) against the default's median 7.0 on the same
# machine: no faster than the default, and less sure of the last 0.5 % of coverage. The tuned values are trial
# 17's as the study printed them: rounded to 2 or 3 significant digits they were not shown no worse (median path
# 1.013 / 1.012 against 1.009 on fresh seeds 3010-3014; docs/results.md, "Rounded defaults").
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
  updates_per_batch: 16         # one update per 32 frames (the default: one per 64)
  stages:
    - {name: explore, frames: 600000, sigma_deg: 5.852490021561212, until_coverage: 91.14012602475304}
    - {name: retrain, frames: 400000, sigma_deg: 3.100065896431264, until_coverage: 99.75675686043469}
  until_coverage: 99.5          # the whole training ends at 99.5 % on the coarse grid (the default: 100)
