# @package _global_
# The weight search on three zones (or any map): w1, w2, w3 of the reward, ranked like the one-zone
# search (area_frames_path: the feasible grid starts, then the frames to the stop, then the median
# path; docs/sweeps.md). Each trial is the default's run: its stop rule (training.until_coverage with
# until_path_ratio, or the plateau: training.plateau_evals, plateau_coverage), which ends the default on
# three zones at 180-260k frames. On top of it a frame cap, the same for every trial and unlike a
# wall-clock cap blind to the machine's load: each stage's budget cut to 250k frames (the default's: 600k and
# 400k), so a run ends at most 250k frames after its explore stage (which the default on three zones ends at
# 50-160k), and a weight set that never reaches the plateau's coverage does not train for 1M frames.
#   python -m pathrl.train -m hydra/sweeper=optuna search=triple scenario=triple logging.progress=false
#   python -m pathrl.train -m hydra/sweeper=optuna search=triple scenario=random scenario.n_zones=3 \
#       scenario.layout_seed=33 logging.progress=false                       # one generated map
# Results: docs/results.md, "Tuning w1, w2, w3 on three zones" and its "On one generated map, ranked
# the same way".
hydra:
  sweep:
    dir: sweeps
  sweeper:
    n_trials: 30
    sampler:
      seed: 0
    params:
      reward.w1: tag(log, interval(500.0, 50000.0))   # attraction, the default's 5000
      reward.w2: tag(log, interval(1.0, 1000.0))      # repulsion, the default's 10 (the paper's 120, eq. e:reward1)
      reward.w3: tag(log, interval(0.001, 1.0))       # energy, the default's 0.1
      training.max_minutes: null
      training.stages.0.frames: 250000                # the frame cap (the default's stages: 600k and 400k)
      training.stages.1.frames: 250000
      logging.onnx: false              # a trial needs no ONNX export (its policy.pt2 is written)
    enqueue:
      - {reward.w1: 5000, reward.w2: 10, reward.w3: 0.1}    # trial 0: the default's weights
