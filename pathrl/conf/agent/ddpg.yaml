# DDPG (the paper's method): TorchRL's DDPGLoss with soft-updated target networks.
name: ddpg
hidden: [128, 128]          # both MLPs; they scale the raw observation inside (pathrl/agents.py)
features: relative          # the networks' inputs: relative adds to (x, y, heading, time) the goal's and each zone's
                            # bearing from the heading and distance (pathrl/agents.py RelativeFeatures); absolute: not
                            # (the default before 2026-12-18); measured: docs/results.md, "Near-optimal by default"
near_scale: 0               # with relative: the nearness inputs of agent=td3 (agent.near_scale), off here: not measured with DDPG
actor_lr: 1.0e-3
critic_lr: 1.0e-3
gamma: 0.99
tau: 0.005                  # soft update of the targets after every gradient step
batch_size: 256
loss_function: l2
compile: false              # torch.compile TorchRL's loss (fullgraph) in every update: the same results to rounding;
                            # the first updates compile it (~50 s cold on the 2-core CPU, 15-25 s with a warm cache),
                            # and on that CPU it does not pay: docs/results.md, "Compiled updates"
compile_cache: ~/.cache/pathrl/inductor  # with compile: TORCHINDUCTOR_CACHE_DIR unless already set, kept
                            # across runs so that a rerun reuses the kernels; null: torch's /tmp/torchinductor_$USER
