# The feasible set (SPEC section 7).
grid: 101                   # final evaluation: grid x grid starts over scenario.start_region, an integer >= 2
periodic_grid: 31           # coarse grid evaluated during training (its coverage stops stages and training, and the
                            # best policy is kept), an integer >= 2
every_frames: 16384         # periodic evaluation interval, in collected frames, an integer >= 1
examples: 4                 # example paths drawn inside and outside the set, an integer >= 0
keep_best: coverage_then_path   # which evaluated policy is kept (pathrl/schedule.py): coverage (the highest) |
                                # coverage_then_steps (at about equal coverage, the fewer steps) | coverage_then_path
                                # (at about equal coverage, the shorter eval/path_ratio) | start (the fewest steps from
                                # scenario.start, then coverage)
checkpoint_minutes: []      # minutes > 0, e.g. [1, 3, 6, 10]: the best policy as of m minutes ->
                            # checkpoints/best_at_<m>min.pt (pathrl.bench); []: none
