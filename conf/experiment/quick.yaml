# @package _global_
# The `make run` default (with the default action=apf): a real PA-RL run of a few minutes on 2 cores. Shorter than the paper's
# budget, so the warm-up is cut from 888 to 150 decisions (documented deviation).
budget_physics_steps: 1200000
algo:
  warmup_decisions: 150
eval:
  every_physics_steps: 300000
  at_start: true
