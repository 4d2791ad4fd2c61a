# @package _global_
# The weight search on three zones: w1, w2, w3 of the reward, maximising the
# feasible area over the whole square, each trial on the same frame budget (200k frames, a
# fifth of the default's: 150k exploring at 5 deg, 50k retraining at 2 deg, no early stop, no
# wall-clock cap), so a busy machine slows a trial but does not shorten its training.
#   python -m pathrl.train -m hydra/sweeper=optuna search=triple experiment=triple_paper        # (a) as printed
#   python -m pathrl.train -m hydra/sweeper=optuna search=triple experiment=triple_generalist   # (b) the default
#   (add hydra/launcher=joblib hydra.launcher.n_jobs=2 for two trials at a time)
# Results: docs/results.md, "Tuning w1, w2, w3 on three zones".
hydra:
  sweep:
    dir: sweeps
  sweeper:
    n_trials: 30
    sampler:
      seed: 0
    params:
      reward.w1: tag(log, interval(500.0, 50000.0))   # attraction, paper 5000
      reward.w2: tag(log, interval(1.0, 1000.0))      # repulsion, paper 120 (eq. e:reward1)
      reward.w3: tag(log, interval(0.001, 1.0))       # energy, paper 0.1
      training.max_minutes: null
      training.stages: "[{name:explore,frames:150000,sigma_deg:5.0,until_coverage:null},{name:retrain,frames:50000,sigma_deg:2.0,until_coverage:null}]"
      evaluation.every_frames: 40000   # 5 periodic evaluations (the kept policy is the best of them)
      logging.onnx: false              # a trial needs no ONNX export (its policy.pt2 is written)
    enqueue:
      - {reward.w1: 5000, reward.w2: 120, reward.w3: 0.1}   # the paper's three-zone weights
      - {reward.w1: 5000, reward.w2: 30, reward.w3: 0.1}    # triple_specialised's
