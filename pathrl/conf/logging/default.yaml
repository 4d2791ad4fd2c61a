# Where a run's outputs go (the run directory is Hydra's output dir under logs/).
csv: true                   # metrics (train/, eval/, loss/, time/) via TorchRL's CSVLogger: true | false
tensorboard: false          # also TensorBoard (needs the tensorboard package): true | false
progress: true              # tqdm bar with success rate, return and losses: true | false
mcap: true                  # episodes.mcap (pathrl.mcap): every evaluation episode, every k-th training episode
mcap_train_every: 50        # k, an integer >= 1
mcap_grid_steps: false      # per-step messages for the final grid too (large); summaries and paths always
mcap_eval_steps: false      # per-step messages for the periodic evaluations too (summaries and paths always)
onnx: true                  # policy.onnx beside policy.pt2 (needs the onnx extra: pip install pathrl[onnx])
