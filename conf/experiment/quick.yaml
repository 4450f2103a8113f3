# @package _global_
# The `make run` default (with the default action=apf): a real PA-RL run of a few minutes on 2
# cores. 2e6 physics steps (1000 decisions) instead of the paper's 5e6, so the warm-up is cut from
# 888 to 100 decisions to leave ~900 gradient steps (documented deviation).
budget_physics_steps: 2000000
algo:
  warmup_decisions: 100
eval:
  every_physics_steps: 500000
  at_start: true
