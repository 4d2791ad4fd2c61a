# The paper's two stages (section 2.2): exploration with sigma in [3, 5] deg, then
# retraining with a smaller sigma, continuing from the same networks and buffer.
frames_per_batch: 1024      # collector batch: num_envs agents x (frames_per_batch / num_envs) steps
updates_per_batch: 64       # gradient steps per collector batch
init_random_frames: 4096    # uniform random actions before the first update
buffer_size: 1000000
stages:
  - {name: explore, frames: 600000, sigma_deg: 5.0}
  - {name: retrain, frames: 300000, sigma_deg: 2.0}
max_minutes: null           # wall-clock cap on training (evaluation time included), or null
