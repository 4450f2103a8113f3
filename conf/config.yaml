# parl experiment config. Compose with Hydra: python -m parl.main action=tcp_vel seed=1
# Every field is documented where it is declared (see the group files).
defaults:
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

seed: 0                   # one seed for torch, numpy, the simulator noise and replay sampling
budget:                   # training budget (reading R1; docs/design.md "Budget unit")
  unit: decisions         # decisions (policy decisions = environment steps of the paper's text; docs/readings.md R1)
                          # | physics_steps (1 kHz simulation steps: equal simulated time for every method)
  amount: 5000000         # in budget.unit; the run stops at the first batch boundary at or past it
                          # (paper: "5x10^6 environment steps", Sec. Experiments). The default preset
                          # (experiment=quick) sets its own; these values hold under presets that set none
                          # (shared_reference, ablation_*: paper scale) and with ~experiment
checkpoint_every_s: 600   # also checkpoint when this many wall-clock seconds passed since the last
                          # checkpoint (a kill loses at most that much work); 0: only at evaluations
resume: null              # path of a run dir to continue (checkpoint + CSVs) with the config stored in its
                          # checkpoint; null starts fresh (a run dir holding a checkpoint of the same config continues)
resume_allow: []          # fields (or groups: algo) a continued run may take from config.yaml or the command
                          # line although its checkpoint stored another value; each change is appended to
                          # <run dir>/config_changes.jsonl. Any other differing field is refused
run_name: ${action.name}_s${seed}   # name of the run in loggers
progress: true            # tqdm progress bar on stderr
torch_threads: 1          # torch intra-op threads per run (1: two runs share the 2 cores well)
device: cpu               # learner device (networks, replay storage, SAC update): cpu | cuda | auto
                          # (cuda if visible, else cpu); collection and evaluation stay on the CPU.
                          # cpu by default: the CUDA path has not been run on a GPU yet (docs/performance.md)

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
