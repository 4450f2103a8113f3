# @package _global_
# Ablation: how long the APF parameters are held per decision (paper: 2 s).
#   python -m parl.main -m experiment=ablation_decision_period      (4 runs: 0.5, 1, 2, 4 s)
# With budget.unit=decisions (the default) every period gets the same number of decisions; add
# budget.unit=physics_steps for equal simulated time instead (shorter periods, more decisions).
defaults:
  - override /action: apf
hydra:
  sweeper:
    params:
      action.decision_period: 0.5,1.0,2.0,4.0
