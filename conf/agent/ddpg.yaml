# DDPG (the paper's method): TorchRL's DDPGLoss with soft-updated target networks.
name: ddpg
hidden: [128, 128]          # both MLPs; they scale the raw observation inside (pathrl/agents.py)
actor_lr: 1.0e-3
critic_lr: 1.0e-3
gamma: 0.99
tau: 0.005                  # soft update of the targets after every gradient step
batch_size: 256
loss_function: l2
