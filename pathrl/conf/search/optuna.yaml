# @package _global_
# The Optuna search over the reward weights of eq. e:reward (SPEC section 7): what is
# tuned, over which ranges, for how many trials, on which budget per trial.
#   python -m pathrl.train -m hydra/sweeper=optuna                                   # seeded TPE
#   python -m pathrl.train -m hydra/sweeper=optuna hydra/sweeper/sampler=gp           # or cmaes
#   python -m pathrl.train -m hydra/sweeper=optuna debug=smoke hydra.sweeper.n_trials=4
#   python -m pathrl.train -m hydra/sweeper=optuna 'hydra.sweeper.directions=[maximize,minimize]' \
#       'hydra.sweeper.objectives=[feasible_area,median_path_ratio]'      # two objectives (docs/sweeps.md)
# The sweeper (storage, resume, outputs): hydra/sweeper/optuna.yaml and docs/sweeps.md.
hydra:
  sweep:
    dir: sweeps             # a study lives in sweeps/<study_name>/: study.db, best.yaml, trials.csv,
                            # plots, sweep.log, and trials/<number>/ (each trial's run directory)
  sweeper:
    n_trials: 30            # in total: rerunning the command resumes the study and runs only the missing ones
    sampler:
      seed: 0               # a resumed sweep derives its seed from this and the trials already stored
    params:
      reward.w1: tag(log, interval(500.0, 50000.0))   # attraction, paper 5000
      reward.w2: tag(log, interval(1.0, 1000.0))      # repulsion, paper 10
      reward.w3: tag(log, interval(0.001, 1.0))       # energy (|A| in degrees), paper 0.1
      # the per-trial training budget, the same for every trial: a wall-clock cap on top of
      # the stage frames (training.stages, 900k frames); debug=smoke trials end well before it
      training.max_minutes: 5
    enqueue:                # trial 0 of every study: the paper's weights, the baseline to beat
      - {reward.w1: 5000, reward.w2: 10, reward.w3: 0.1}
