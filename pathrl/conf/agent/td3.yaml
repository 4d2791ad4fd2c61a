# TD3 (Fujimoto et al. 2018): TorchRL's TD3Loss beside DDPG, same env, collector, buffer and evaluation.
#   python -m pathrl.train agent=td3
# Twin critics (the target takes their minimum), target policy smoothing (clipped Gaussian
# noise on the target actor's action) and delayed actor updates: the actor's Adam step and
# the soft update of both targets happen every policy_delay-th gradient step (pathrl/train.py,
# make_td3_update). The defaults are Stable-Baselines3's TD3 defaults in pathrl's units
# (SB3's 0.2 and 0.5 of the [-1, 1] action: 3 and 7.5 deg of the 15-deg bound).
name: td3
hidden: [128, 128]          # both MLPs (twin critics: two copies of the critic), as for DDPG
features: relative          # the networks' inputs: relative adds to (x, y, heading, time) the goal's and each zone's
                            # bearing from the heading and distance (pathrl/agents.py RelativeFeatures); absolute: not
                            # (the default before 2026-12-18); measured: docs/results.md, "Near-optimal by default"
near_scale: 50              # with relative: each point's nearness exp(-e / 50) too (e: distance to a zone's edge or the
                            # goal), the scale the edge-following shortest paths steer at; 0: off (pathrl/agents.py)
actor_lr: 1.8107994059438685e-3   # lr, tau and batch: the third speed study's trial 38 (seventh session, 2026-12-18;
critic_lr: 2.155130372250493e-3   # docs/results.md, "The third speed study"); before: 1e-3, 1e-3, 0.005, 256
gamma: 0.99
tau: 0.010375512868429117   # soft update of the targets after every actor step
batch_size: 128
loss_function: l2
compile: false              # torch.compile TorchRL's loss (fullgraph) in every update: the same results to rounding;
                            # the first updates compile it (~50 s cold on the 2-core CPU, 15-25 s with a warm cache),
                            # and on that CPU it does not pay: docs/results.md, "Compiled updates"
compile_cache: ~/.cache/pathrl/inductor  # with compile: TORCHINDUCTOR_CACHE_DIR unless already set, kept
                            # across runs so that a rerun reuses the kernels; null: torch's /tmp/torchinductor_$USER
policy_noise_deg: 3.0       # target policy smoothing: sigma of the noise on the target action
noise_clip_deg: 7.5         # ... clipped to +/- this
policy_delay: 2             # one actor (and target) update per this many critic updates
