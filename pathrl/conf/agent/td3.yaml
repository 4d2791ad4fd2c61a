# TD3 (Fujimoto et al. 2018): TorchRL's TD3Loss beside DDPG, same env, collector, buffer and evaluation.
#   python -m pathrl.train agent=td3
# Twin critics (the target takes their minimum), target policy smoothing (clipped Gaussian
# noise on the target actor's action) and delayed actor updates: the actor's Adam step and
# the soft update of both targets happen every policy_delay-th gradient step (pathrl/build.py).
# The smoothing noise is Stable-Baselines3's in pathrl's units (SB3's 0.2 and 0.5
# of the [-1, 1] action: 3 and 7.5 deg of the 15-deg bound); the learning rates, tau and batch size
# are the speed study's (search/speed.yaml; docs/results.md).
name: td3
hidden: [128, 128]          # hidden layer widths of both MLPs, positive integers (twin critics: two copies)
features: relative          # the networks' inputs: relative | absolute. relative adds to (x, y, heading, time) the
                            # goal's and each zone's bearing from the heading and distance (pathrl/agents.py
                            # RelativeFeatures); absolute: (x, y, heading, time) alone
near_scale: 50              # with relative: each point's nearness exp(-e / near_scale) too (e: distance to a zone's
                            # edge or the goal, world units), the scale the edge-following shortest paths steer at;
                            # a number >= 0, 0: off (pathrl/agents.py)
actor_lr: 1.8e-3            # Adam's learning rate of the actor, > 0
critic_lr: 2.2e-3           # Adam's learning rate of the twin critics, > 0
gamma: 0.99                 # discount per step, in (0, 1]
tau: 0.01                   # soft update of the targets after every actor step: target += tau (online - target),
                            # in (0, 1]
batch_size: 128             # transitions per gradient step, an integer >= 1
loss_function: l2           # the critics' regression loss: l2 | l1 | smooth_l1
compile: false              # torch.compile TorchRL's loss (fullgraph) in every update: the same results to rounding;
                            # the first updates compile it (~50 s cold on a 2-core CPU, 15-25 s with a warm cache),
                            # and on such a CPU it does not pay (docs/results.md, "Compiled updates")
compile_cache: ~/.cache/pathrl/inductor  # with compile: TORCHINDUCTOR_CACHE_DIR unless already set, kept
                            # across runs so that a rerun reuses the kernels; null: torch's /tmp/torchinductor_$USER
policy_noise_deg: 3.0       # target policy smoothing: the noise's standard deviation on the target action, deg, >= 0
noise_clip_deg: 7.5         # ... clipped to +/- this, deg, >= 0
policy_delay: 2             # one actor (and target) update per this many critic updates, an integer >= 1
