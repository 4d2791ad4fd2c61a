_target_: pathrl.sweep.OptunaSweeper
defaults:
  - sampler: tpe
direction: maximize
n_trials: 30
foo: 1
