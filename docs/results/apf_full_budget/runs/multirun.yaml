hydra:
  run:
    dir: outputs/runs/${now:%Y-%m-%d_%H-%M-%S}_${action.name}_s${seed}
  sweep:
    dir: /work/parl_sweep/apf_full
    subdir: ${action.name}_s${seed}
  launcher:
    _target_: hydra._internal.core_plugins.basic_launcher.BasicLauncher
  sweeper:
    _target_: hydra._internal.core_plugins.basic_sweeper.BasicSweeper
    max_batch_size: null
    params: null
  help:
    app_name: ${hydra.job.name}
    header: '${hydra.help.app_name} is powered by Hydra.

      '
    footer: 'Powered by Hydra (https://hydra.cc)

      Use --hydra-help to view Hydra specific help

      '
    template: '${hydra.help.header}

      == Configuration groups ==

      Compose your configuration from those groups (group=option)


      $APP_CONFIG_GROUPS


      == Config ==

      Override anything in the config (foo.bar=value)


      $CONFIG


      ${hydra.help.footer}

      '
  hydra_help:
    template: 'Hydra (${hydra.runtime.version})

      See https://hydra.cc for more info.


      == Flags ==

      $FLAGS_HELP


      == Configuration groups ==

      Compose your configuration from those groups (For example, append hydra/job_logging=disabled
      to command line)


      $HYDRA_CONFIG_GROUPS


      Use ''--cfg hydra'' to Show the Hydra config.

      '
    hydra_help: ???
  hydra_logging:
    version: 1
    formatters:
      simple:
        format: '[%(asctime)s][HYDRA] %(message)s'
    handlers:
      console:
        class: logging.StreamHandler
        formatter: simple
        stream: ext://sys.stdout
    root:
      level: INFO
      handlers:
      - console
    loggers:
      logging_example:
        level: DEBUG
    disable_existing_loggers: false
  job_logging:
    version: 1
    formatters:
      simple:
        format: '[%(asctime)s][%(name)s][%(levelname)s] - %(message)s'
    handlers:
      console:
        class: logging.StreamHandler
        formatter: simple
        stream: ext://sys.stdout
      file:
        class: logging.FileHandler
        formatter: simple
        filename: ${hydra.runtime.output_dir}/${hydra.job.name}.log
    root:
      level: INFO
      handlers:
      - console
      - file
    disable_existing_loggers: false
  env: {}
  mode: MULTIRUN
  searchpath: []
  callbacks: {}
  output_subdir: .hydra
  overrides:
    hydra:
    - hydra.sweep.dir=/work/parl_sweep/apf_full
    - hydra.mode=MULTIRUN
    task:
    - experiment=quick
    - action=apf
    - seed=0,1,2
    - logger=csv
    - progress=false
  job:
    name: main
    chdir: false
    override_dirname: action=apf,experiment=quick,logger=csv,progress=false,seed=0,1,2
    id: ???
    num: ???
    config_name: config
    env_set: {}
    env_copy: []
    config:
      override_dirname:
        kv_sep: '='
        item_sep: ','
        exclude_keys: []
  runtime:
    version: 1.3.8
    version_base: '1.3'
    cwd: /work/parl_sweep/src_apf
    config_sources:
    - path: hydra.conf
      schema: pkg
      provider: hydra
    - path: /work/parl_sweep/src_apf/conf
      schema: file
      provider: main
    - path: ''
      schema: structured
      provider: schema
    output_dir: ???
    choices:
      debug: null
      experiment: quick
      logger: csv
      eval: grid
      action: apf
      algo: sac
      env: peg_in_hole
      hydra/env: default
      hydra/callbacks: null
      hydra/job_logging: default
      hydra/hydra_logging: default
      hydra/hydra_help: default
      hydra/help: default
      hydra/sweeper: basic
      hydra/launcher: basic
      hydra/output: default
  verbose: false
seed: 0
budget_physics_steps: 5000000
resume: null
run_name: ${action.name}_s${seed}
progress: false
torch_threads: 1
env:
  task:
    hole_offset_range: 0.05
    goal_estimate_std: 0.0015
    goal_obs_noise_std:
    - 0.0005
    - 0.0005
    - 0.0003
    force_noise_std: 0.2
    torque_noise_std: 0.02
    start_height: 0.03
    goal_depth: 0.02
    success_depth_tol: 0.003
    success_lateral_tol: 0.0028
    success_hold: 2.0
    timeout: 20.0
    workspace_margin_xy: 0.075
    workspace_above_start: 0.03
    reward_scale: 10.0
    reward_sharpness: 45.0
    success_bonus: 60.0
    saturation_limit: 0.5
    frozen_noise: false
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
  obs_scale:
    length: 0.05
    force: 10.0
    torque: 1.0
algo:
  name: sac
  hidden_sizes:
  - 256
  - 256
  activation: relu
  batch_size: 256
  tau: 0.005
  lr: 0.0005
  gamma: 0.6
  buffer_size: 60000
  warmup_decisions: 888
  warmup_scale: 1.0
  utd_ratio: 1.0
  frames_per_batch: 1
  alpha_init: 1.0
  num_envs: 1
  collector_backend: serial
action:
  name: apf
  num_gaussians: 2
  offset_low:
  - -0.05
  - -0.05
  - -0.01
  offset_high:
  - 0.05
  - 0.05
  - 0.06
  linear_weight_range:
  - 0.2
  - 0.8
  gaussian_weight_ranges:
  - - 0.0
    - 0.12
  - - 0.0
    - 0.12
  gaussian_sigma_ranges_mm:
  - - 20.0
    - 80.0
  - - 8.0
    - 30.0
  velocity_gain: 0.3
  length_scale: 0.05
  eps: 1.0e-06
  decision_period: 2.0
  reference_period: 0.01
eval:
  grid_mm:
  - -50.0
  - 0.0
  - 50.0
  trials: 3
  every_physics_steps: 1000000
  at_start: true
  seed: 12345
  save_trajectory_hz: 100
logger:
  backend: csv
