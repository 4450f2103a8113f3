# @package hydra.help
# `parl-train --help` / `python -m parl.main --help`: what to type, not the whole config
# (`--cfg job` prints that). tests/test_entry_points.py checks that every group and preset is named.
app_name: parl-train
header: |-
  parl-train (python -m parl.main): train one SAC run of an action interface on the simulated Franka
  peg-in-hole task. Hydra overrides: key=value, group=option; -m sweeps comma lists.
footer: |-
  More: --cfg job (the composed config), --info defaults (where each value comes from),
  -sc install=bash (tab completion for parl-train), README.md and docs/ (design, results, performance).
template: |-
  ${hydra.help.header}

  Usage: parl-train [group=option ...] [key=value ...] [-m]
  e.g.   parl-train                                  PA-RL, experiment=quick (~5-12 min here)
         parl-train action=vices experiment=smoke    seconds
         parl-train -m action=apf,tcp_vel seed=0,1,2 hydra/launcher=local2

  Presets (experiment=, one replaces the default quick):
    quick                   default. PA-RL 3,000 decisions (~5-12 min); a baseline 1.5e6 physics steps (~25-45 min)
    smoke                   seconds: tiny budget, networks and grid (tests)
    equal_decisions         10^4 decisions per method, 10 % warm-up, tuned learner values (~4-20 min per run)
    equal_time              5e6 physics steps per method (PA-RL ~9-13 min, a baseline ~1.2-2.7 h)
    confirmatory            equal_time with the paper's learning rates; keeps candidate weights
    paper                   5e6 decisions per method: cluster scale (PA-RL ~4.5 days, a baseline ~1 day)
    tuning_equal_decisions  the recorded learner search (seed 100, 4,000 decisions)
    shared_reference, ablation_num_gaussians, ablation_decision_period, ablation_no_ft
                            ablations; they carry their own sweep (-m) at the paper budget

  Config groups:
    action=apf|tcp_vel|tcp_pose|vices      action interface (PA-RL's potential field or a baseline)
    algo=sac|sac_torchrl                   SAC learner: FastSACLoss (default) or TorchRL's SACLoss
    logger=wandb|csv|tensorboard|none      scalar logger (wandb offline); train.csv/eval.csv always
    task=peg_in_hole|peg_in_hole_tight|surface_following   the task (fills env.task): the paper's block | 0.25 mm clearance | sliding under a force band
    env=peg_in_hole                        the robot side: controller gains, reference bounds, obs scales
    eval=grid                              3x3-grid evaluation protocol (27 episodes)
    tuned_set=none|equal_decisions|paper_lr|quick   per-method learner values a preset picks
    debug=default                          tiny and verbose, for stepping through
    hydra/launcher=local2|slurm            two local jobs at a time (joblib) | Slurm (submitit)

  Most-used fields:
    seed=0                      torch, numpy, simulator noise and replay sampling
    budget.unit=decisions       decisions | physics_steps (1 kHz steps: equal simulated time)
    budget.amount=N             training budget in budget.unit
    eval.every=N                evaluation period in budget.unit; eval.at_start=true|false
    algo.lr, algo.alpha_init    learner values (action files hold the paper's per method)
    algo.matmul_precision=fp32  bf16 only pays on CPUs with native bf16 (AVX512-BF16 or AMX)
    algo.num_envs=1             parallel training envs (with algo.collector_backend=parallel)
    progress=true               progress bar on stderr; checkpoint_every_s=600; device=cpu|cuda|auto
    resume=<run dir>            continue a killed run with its own config
    hydra.run.dir, hydra.sweep.dir   where a run / a sweep writes (default outputs/runs, outputs/multirun)

  Every field, its default and what it does (declared once, in its group's dataclass):
  ${parl_fields_help:}

  ${hydra.help.footer}
