# @package _global_
# The paper's full protocol: 5e6 physics steps, evaluation on the 27-episode grid.
budget_physics_steps: 5000000
eval:
  every_physics_steps: 250000
  at_start: true
