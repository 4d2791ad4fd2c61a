# @package _global_
# debug=smoke: shrink any run (training, evaluation, sweep trials) to well under a minute.
env:
  num_envs: 16
  max_steps: 120
training:
  frames_per_batch: 256
  updates_per_batch: 4
  init_random_frames: 256
  buffer_size: 20000
  stages:
    - {name: explore, frames: 2048, sigma_deg: 5.0, until_coverage: null}
    - {name: retrain, frames: 1024, sigma_deg: 2.0, until_coverage: null}
  until_coverage: null      # the stages' whole budgets: a fixed length of run
  plateau_evals: null        # nor a plateau (training.plateau_evals)
agent:
  hidden: [32, 32]
  batch_size: 64
evaluation:
  grid: 11
  periodic_grid: 7
  every_frames: 1024
logging:
  progress: false
  onnx: false               # the ONNX export costs seconds; tests/test_plan.py tests it
