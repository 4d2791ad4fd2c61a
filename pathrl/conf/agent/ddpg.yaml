# DDPG (the paper's method): TorchRL's DDPGLoss with soft-updated target networks.
#   python -m pathrl.train agent=ddpg
name: ddpg
hidden: [128, 128]          # hidden layer widths of both MLPs, positive integers; they scale the raw observation
                            # inside (pathrl/agents.py)
features: relative          # the networks' inputs: relative | absolute. relative adds to (x, y, heading, time) the
                            # goal's and each zone's bearing from the heading and distance (pathrl/agents.py
                            # RelativeFeatures); absolute: (x, y, heading, time) alone, the paper's
near_scale: 0               # with relative: each point's nearness exp(-e / near_scale) too (agent=td3's inputs),
                            # a number >= 0; 0: off, as here
actor_lr: 1.0e-3            # Adam's learning rate of the actor, > 0
critic_lr: 1.0e-3           # Adam's learning rate of the critic, > 0
gamma: 0.99                 # discount per step, in (0, 1]
tau: 0.005                  # soft update of the targets after every gradient step: target += tau (online - target),
                            # in (0, 1]
batch_size: 256             # transitions per gradient step, an integer >= 1
loss_function: l2           # the critic's regression loss: l2 | l1 | smooth_l1
compile: false              # torch.compile TorchRL's loss (fullgraph) in every update: the same results to rounding;
                            # the first updates compile it (~50 s cold on a 2-core CPU, 15-25 s with a warm cache),
                            # and on such a CPU it does not pay (docs/results.md, "Compiled updates")
compile_cache: ~/.cache/pathrl/inductor  # with compile: TORCHINDUCTOR_CACHE_DIR unless already set, kept
                            # across runs so that a rerun reuses the kernels; null: torch's /tmp/torchinductor_$USER
