seed: 0
threads: 1
resume: null
device: auto
scenario:
  name: random${.n_zones}_s${.layout_seed}
  n_zones: 3
  layout_seed: 500000
  radius_range:
  - 60
  - 240
  min_gap: 20
  zones: null
  goal: null
  goal_radius: 20
  start_region:
  - - -500
    - 500
  - - -500
    - 500
  world:
  - - -750
    - 750
  - - -750
    - 750
  start: null
  start_spread: 0
reward:
  name: apf_delta
  w1: 5000
  w2: 10
  w3: 0.1
  S1:
  - - 57600
    - 100
  - - 100
    - 57600
  S2:
  - - 57100
    - 100
  - - 100
    - 57100
  step_penalty: 10
  goal_bonus: 0
  collision_penalty: 1000
  out_of_bounds_penalty: 1000
  timeout_penalty: 0
  scale: 0.01
  shaping_gamma: 0.99
  w4: 1
env:
  num_envs: 128
  speed: 40
  dt: 0.25
  max_turn_deg: 15
  max_steps: 300
  smart_heading: true
  initial_heading: 0
  heading_inflate: 1.05
  start_mix: 0.0
  start_margin: 0
  random_heading_share: 0.0
agent:
  name: td3
  hidden:
  - 256
  - 256
  features: relative
  near_scale: 50
  actor_lr: 0.0018
  critic_lr: 0.0022
  gamma: 0.99
  tau: 0.01
  batch_size: 128
  loss_function: l2
  compile: false
  compile_cache: ~/.cache/pathrl/inductor
  policy_noise_deg: 3.0
  noise_clip_deg: 7.5
  policy_delay: 2
training:
  frames_per_batch: 512
  updates_per_batch: 8
  init_random_frames: 4096
  buffer_size: 1000000
  stages:
  - name: explore
    frames: 1048576
    sigma_deg: 4.8
    until_coverage: null
  until_coverage: null
  until_path_ratio: 1.018
  path_wait_frames: 98304
  plateau_evals: null
  plateau_coverage: 95.0
  focus_failures: 0.0
  focus_spread: 33.0
  max_minutes: 16
  checkpoint_every_s: 60
  checkpoint_every_frames: null
evaluation:
  grid: 51
  periodic_grid: 31
  every_frames: 131072
  examples: 4
  keep_best: coverage_then_path
  checkpoint_minutes: []
logging:
  csv: true
  tensorboard: false
  progress: true
  mcap: false
  mcap_train_every: 50
  mcap_grid_steps: false
  mcap_eval_steps: false
  onnx: true
any_map:
  max_zones: 5
  nearest: 5
  subgoal: true
  maps: 4096
  first_seed: 1000000
  min_zones: 1
  keep: last
