# The paper's two stages (section 2.2): exploration with sigma in [3, 5] deg until a
# threshold or a budget, then retraining with a smaller sigma, continuing from the same
# networks and replay buffer. A stage ends when its frame budget is spent, or at a
# periodic evaluation whose coverage (evaluation.periodic_grid) reaches until_coverage. The whole
# training ends at the first periodic evaluation that reaches training.until_coverage.
# The collector batch, the update ratio and the stages' sigma and until_coverage are the speed study's
# (search/speed.yaml; docs/results.md).
frames_per_batch: 512       # collector batch, in frames: env.num_envs agents x (frames_per_batch / num_envs) steps;
                            # an integer >= 1
updates_per_batch: 8        # gradient steps per collector batch (here one per 64 frames), an integer >= 0
init_random_frames: 4096    # frames of uniform random actions before the first update, an integer >= 0
buffer_size: 1000000        # replay buffer capacity, in transitions, an integer >= 1
stages:                     # in order; each {name, frames (budget, >= 0), sigma_deg (exploration noise's standard
                            # deviation, deg, >= 0), until_coverage (%, in [0, 100], or null: the whole budget)}
  - {name: explore, frames: 600000, sigma_deg: 4.8, until_coverage: 90.0}
  - {name: retrain, frames: 400000, sigma_deg: 2.1, until_coverage: 100.0}
until_coverage: 100.0       # the whole training ends at the first periodic evaluation whose coverage reaches this,
                            # whatever the stage: %, in [0, 100]; null: the stages alone end it
until_path_ratio: 1.018     # with until_coverage: the training ends only where the periodic grid's median path is also
                            # at most this x the exact optimum (eval/path_ratio): a number >= 1; null: coverage alone
path_wait_frames: 98304     # ... but waits for the paths at most this many frames after the first evaluation with the
                            # coverage: an integer >= 0; null: no limit. The keeper (evaluation.keep_best) has the best
                            # evaluated policy
plateau_evals: 3            # or the training ends where this many periodic evaluations in a row found neither a higher
                            # coverage nor, at the best coverage, a shorter median path (while above until_path_ratio):
                            # maps whose coarse grid does not reach until_coverage (starts on a zone's edge). An
                            # integer >= 1; null: off
plateau_coverage: 95.0      # ... once the best periodic coverage is at least this, %, in [0, 100]
focus_failures: 0.0         # the share of the training env's random starts drawn near the failing grid starts of the
                            # last periodic evaluation: in [0, 1); 0: uniform only
focus_spread: 33.0          # ... uniformly within this of one of them: the half-width of a square, world units, > 0
                            # (~ the 31 x 31 grid's spacing)
max_minutes: null           # wall-clock cap on training (evaluation time included), minutes > 0; null: none
checkpoint_every_s: 60      # checkpoints/last.pt every this many seconds of training, > 0 (exact resume:
                            # resume=<run dir>)
checkpoint_every_frames: null  # or every this many frames, an integer >= 1 (then the seconds are not used); null: by
                               # seconds
