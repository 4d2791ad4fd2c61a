# The paper's two stages (section 2.2): exploration with sigma in [3, 5] deg until a
# threshold or a budget, then retraining with a smaller sigma, continuing from the same
# networks and replay buffer. A stage ends when its frame budget is spent, or at a
# periodic evaluation whose coverage (evaluation.periodic_grid) reaches until_coverage. The whole
# training ends at the first periodic evaluation that reaches training.until_coverage.
frames_per_batch: 512       # collector batch: num_envs agents x (frames_per_batch / num_envs) steps
                            # (512, 8 and the stages' sigma and until_coverage: the third speed study's trial 38,
                            # seventh session, 2026-12-18; before: 1024, 64, 5.0 / 98.0 and 2.0: experiment=previous_td3)
updates_per_batch: 8        # gradient steps per collector batch (one per 64 frames)
init_random_frames: 4096    # uniform random actions before the first update
buffer_size: 1000000
stages:
  - {name: explore, frames: 600000, sigma_deg: 4.802033455881886, until_coverage: 90.39018942272992}
  - {name: retrain, frames: 400000, sigma_deg: 2.132376776380589, until_coverage: 100.0}
until_coverage: 100.0       # the whole training ends at the first periodic evaluation whose coverage reaches this (%),
                            # whatever the stage (null: the stages alone end it); 100 (a full coarse grid) since
                            # 2026-12-18 for a final coverage of 99.9 % (99.5: sooner, issue 15's level; docs/results.md,
                            # "Ending at a full coarse grid")
until_path_ratio: 1.018     # with until_coverage: the training ends only where the periodic grid's median path is also at
                            # most this x the exact optimum (eval/path_ratio; null: coverage alone); since the sixth
                            # session (2026-12-18; docs/results.md, "Nearness inputs")
path_wait_frames: 98304     # ... but waits for the paths at most this many frames after the first evaluation with the
                            # coverage (null: no limit); the keeper (evaluation.keep_best) has the best evaluated policy
focus_failures: 0.0         # the share of the training env's random starts drawn near the failing grid starts of the
                            # last periodic evaluation (0: uniform only); docs/results.md, "Training near the failures"
focus_spread: 33.0          # ... uniformly within this of one of them (a square of half-width; ~ the 31 x 31 grid's spacing)
max_minutes: null           # wall-clock cap on training (evaluation time included), or null
checkpoint_every_s: 60      # checkpoints/last.pt every this many seconds of training (exact resume: resume=<run dir>)
checkpoint_every_frames: null  # or every this many frames (then the seconds are not used)
