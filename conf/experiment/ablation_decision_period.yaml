# @package _global_
# Ablation: how long the APF parameters are held per decision (paper: 2 s).
#   python -m parl.main -m experiment=ablation_decision_period      (4 runs: 0.5, 1, 2, 4 s)
# The budget stays in physics steps, so shorter periods mean more decisions per run.
defaults:
  - override /action: apf
hydra:
  sweeper:
    params:
      action.decision_period: 0.5,1.0,2.0,4.0
  sweep:
    subdir: ${action.name}_T${action.decision_period}_s${seed}
