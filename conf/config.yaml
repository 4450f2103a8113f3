# parl experiment config. Compose with Hydra: python -m parl.main action=tcp_vel seed=1
# Every field is documented where it is declared: its group's dataclass (`parl-train --help`).
defaults:
  - parl_defaults        # every field's default, from its dataclass (parl.config_schema.store_defaults)
  - _self_               # first, so groups and presets below override these values
  - task: peg_in_hole     # the task (conf/task/, fills env.task): peg_in_hole | peg_in_hole_tight | surface_following
  - env: peg_in_hole      # the robot side of the simulated world: controller gains, reference bounds, obs scales
  - algo: sac             # the learner and its defaults (sac | sac_torchrl)
  - action: apf           # action interface: apf | tcp_vel | tcp_pose | vices
  - optional tuned@algo: ${action}/base   # the method's learner values (conf/tuned/<action>/base.yaml)
  - eval: grid            # fixed 3x3-grid evaluation protocol
  - logger: wandb         # wandb (offline) | csv | tensorboard | none ; train.csv/eval.csv are always written
  - tuned_set: none       # which conf/tuned/<action>/<set>.yaml a preset uses (see below); presets override it
  - experiment: quick     # presets: quick (the default: minutes, shows learning) | smoke | paper | equal_time
                          # | equal_decisions | confirmatory | tuning_equal_decisions | shared_reference | ablation_*
                          # Any experiment=<name> replaces quick; `~experiment` runs none (the budget below)
  - debug: null           # debug presets: default (tiny, verbose)
  # A method's learner values all live in conf/tuned/<action>/: base.yaml (above, every preset) and
  # one file per tuned set (optional), applied here, after the presets, where a preset picks the
  # set (experiment=equal_decisions: `override /tuned_set: equal_decisions`). A group of its own
  # rather than ${experiment}, so list presets (experiment=[smoke,x]) compose. Command-line
  # overrides still win.
  - optional tuned@_global_: ${action}/${tuned_set}
  - override hydra/job_logging: stdout   # log records to stdout, no empty <run dir>/main.log
  - override hydra/help: parl            # `--help`: conf/hydra/help/parl.yaml

# The top-level fields (seed, budget, checkpoint_every_s, resume, resume_allow, run_name, progress,
# torch_threads, device) and every group's fields are declared, with their defaults, ranges and
# docs, in one dataclass per group (parl.config_schema; `parl-train --help` lists them). This file
# and the group files hold choices, presets and overrides only.

hydra:
  run:
    dir: outputs/runs/${now:%Y-%m-%d_%H-%M-%S}_${action.name}_s${seed}
  sweep:
    dir: outputs/multirun/${now:%Y-%m-%d_%H-%M-%S}
    # One readable subdir per job, built from the job's overrides (e.g. action=apf,seed=0), so no
    # two jobs of any sweep share a run dir; overrides that do not change the run are left out.
    subdir: ${parl_job_dir:${hydra:job.override_dirname}}
  job:
    chdir: false
    config:
      override_dirname:
        exclude_keys: [resume, resume_allow, progress, logger, logger.backend, logger.project, checkpoint_every_s]
