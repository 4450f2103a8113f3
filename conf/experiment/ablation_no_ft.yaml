# @package _global_
# Ablation: PA-RL without the force-torque observation (the wrench is dropped from the policy
# input via action.obs_exclude; the controller and the metrics are unchanged).
#   python -m parl.main -m experiment=ablation_no_ft                (runs seeds 0, 1, 2)
defaults:
  - override /action: apf
action:
  obs_exclude: [wrench]
hydra:
  sweeper:
    params:
      seed: 0,1,2
