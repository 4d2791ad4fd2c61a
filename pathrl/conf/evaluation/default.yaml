# The feasible set (SPEC section 7).
grid: 101                   # final evaluation: grid x grid starts over scenario.start_region
periodic_grid: 31           # coarse grid evaluated during training; the best policy is kept
every_frames: 16384         # periodic evaluation interval, in collected frames (32768 before 2026-12-18)
examples: 4                 # example paths drawn inside and outside the set
keep_best: coverage_then_path   # which evaluated policy is kept: coverage | coverage_then_steps | coverage_then_path | start
                                 # (pathrl/schedule.py; coverage_then_path, the default since the sixth session: the shorter
                                 # eval/path_ratio at equal coverage; coverage_then_steps before)
checkpoint_minutes: []      # e.g. [1, 3, 6, 10]: the best policy as of m minutes -> checkpoints/best_at_<m>min.pt (pathrl.bench)
