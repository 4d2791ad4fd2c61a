# @package _global_
# Large batches for an accelerator: 4096 agents in the one batched env, 16384 frames per collector batch
# (4 steps of every agent), 4096 transitions per gradient step: 64 updates x 4096 samples per 16384 frames = 16
# samples per collected frame (the default: 8 x 128 / 512 = 2). The learning rates, tau and the stages are the
# default's.
#   python -m pathrl.train experiment=gpu                      # device=auto: the GPU when CUDA is available
#   python -m pathrl.train experiment=gpu device=cuda:1 agent.compile=true
# Not measured on a GPU: neither its speed nor its time to 99.5 % coverage is known. Tested on the CPU only:
# it composes, and `python -m pathrl.train experiment=gpu debug=smoke device=cpu` runs (tests/test_device.py).
device: auto
env:
  num_envs: 4096             # agents in the batched env
training:
  frames_per_batch: 16384
  updates_per_batch: 64
  init_random_frames: 16384
  buffer_size: 2000000
agent:
  batch_size: 4096
evaluation:
  every_frames: 65536
