# pathrl's Optuna sweeper: `python -m pathrl.train -m hydra/sweeper=optuna`.
# It takes the place of hydra-optuna-sweeper's own `optuna` config (same keys and
# search-space syntax; its sampler configs hydra/sweeper/sampler=tpe|gp|cmaes|random)
# and runs pathrl's sweeper, a Hydra plugin (hydra_plugins/pathrl_sweeper, found by Hydra's
# plugin scan), which adds: n_trials as the study's total across reruns and workers, stale
# trials marked failed (or completed from their run directory) and enqueued ones run again,
# failure reasons stored, a stop at a config error that every trial would share, and
# best.yaml / trials.csv / plots refreshed as trials finish (docs/sweeps.md).
# What is searched, for how long, with which seed: search/optuna.yaml.
_target_: hydra_plugins.pathrl_sweeper.pathrl_sweeper.PathrlSweeper
defaults:
  - sampler: tpe            # hydra/sweeper/sampler/tpe.yaml; or gp, cmaes (hydra-optuna-sweeper's)
direction: maximize         # the task returns feasible_area (one objective); minimize with objectives:
                            #   [time_to_coverage] (the speed study, search/speed.yaml)
directions: null            # two objectives instead: [maximize, minimize], with `objectives` (then leave
                            #   `direction` as it is); docs/sweeps.md, Two objectives
objectives: [area_frames_path]  # the one objective: the most feasible grid starts, then the fewest training frames,
                            #   then the shortest median path, as one number (docs/sweeps.md, The default objective);
                            #   [feasible_area]: the area alone; with directions: [feasible_area, training_s] or
                            #   [feasible_area, median_path_ratio] (the second read from the trial's run dir)
constraints: null           # {objective: upper limit}, e.g. {median_path_ratio: 1.02}: Optuna's constraints
                            #   (feasible at or below the limit); best.yaml is the best feasible trial
pareto_tolerance: 0.1       # two objectives: best.yaml is the Pareto-optimal trial with the largest
                            #   feasible_area whose second objective is at most 10% above the front's best
study_name: null            # null: <scenario>_<reward>[_<experiment>][_<debug>], e.g. single_apf_delta
storage: null               # null: sqlite:///<hydra.sweep.dir>/<study_name>/study.db; or a URL, e.g.
                            #   postgresql+psycopg2://user@host/db (several machines on one study)
n_trials: 30                # trials in the study in total, a positive integer (search/optuna.yaml sets it)
n_jobs: null                # trials launched per batch; null: the launcher's n_jobs (joblib), else 1
params: null                # the search space (search/optuna.yaml)
custom_search_space: null   # as in hydra-optuna-sweeper
enqueue: []                 # trials run first, once per study: [{reward.w1: 5000, reward.w2: 10, reward.w3: 0.1}]
heartbeat_interval: 60      # seconds between a running trial's heartbeats in the storage (null: off)
grace_period: null          # no heartbeat for this long: its worker died, the trial is failed (null: 2 x interval)
plots: true                 # optimization_history.png, param_importances.png, slice.png after each batch
                            #   (and pareto_front.png with two objectives)
