seed: 2
budget:
  unit: physics_steps
  amount: 5000000
checkpoint_every_s: 600
resume: null
resume_allow: []
resume_checkpoint: last
run_name: vices_s2
progress: false
torch_threads: 1
device: cpu
algo:
  name: sac
  loss: fast
  matmul_precision: fp32
  compile: false
  cudagraphs: false
  hidden_sizes:
  - 256
  - 256
  activation: relu
  critic_layer_norm: true
  success_value: absorbing
  batch_size: 256
  tau: 0.005
  lr: 0.0003
  gamma: 0.995
  buffer_size: 200000
  warmup_decisions: 30000
  warmup_fraction: null
  warmup_scale: 1.0
  utd_ratio: 1.0
  frames_per_batch: 16
  alpha_init: 0.1
  num_envs: 1
  collector_backend: serial
eval:
  grid_mm:
  - -50.0
  - 0.0
  - 50.0
  trials: 3
  every: 250000
  at_start: true
  seed: 12345
  save_trajectory_hz: 100
  metrics: []
logger:
  backend: csv
  project: parl
  mode: offline
env:
  controller:
    stiffness:
    - 1000.0
    - 1000.0
    - 1000.0
    damping_ratio: 1.0
    effective_mass: 3.0
    rot_stiffness: 30.0
    rot_damping: 2.0
    null_stiffness: 10.0
    null_damping: 2.0
  bounds:
    v_max: 0.03
    l_max: 0.01
    integration: tick
  obs_scale:
    length: 0.05
    force: 10.0
    torque: 1.0
    velocity: 0.03
  task:
    path_length: 0.08
    offset_range: 0.05
    height_range: 0.003
    tilt_range: 0.02
    goal_estimate_std: 0.001
    goal_obs_noise_std:
    - 0.0005
    - 0.0005
    - 0.0003
    force_noise_std: 0.2
    torque_noise_std: 0.02
    start_height: 0.02
    press_depth: 0.008
    lookahead: 0.01
    contact_force: 0.5
    contact_zone: 0.01
    force_low: 6.0
    force_high: 12.0
    force_abort: 30.0
    track_tol: 0.004
    end_tol: 0.003
    band_fraction: 0.8
    success_hold: 0.25
    timeout: 12.0
    workspace_margin: 0.02
    workspace_below: 0.04
    workspace_above_start: 0.03
    approach_until: path
    reward_scale: 10.0
    success_bonus: 60.0
    saturation_limit: 0.5
    frozen_noise: false
    target_from: estimate
    name: surface_following
action:
  name: vices
  max_increment: 0.002
  stiffness_low:
  - 200.0
  - 200.0
  - 250.0
  stiffness_high:
  - 800.0
  - 800.0
  - 900.0
  damping_low:
  - 0.7
  - 0.7
  - 0.8
  damping_high:
  - 1.6
  - 1.6
  - 1.85
  decision_period: 0.016
  reference_bounds: []
