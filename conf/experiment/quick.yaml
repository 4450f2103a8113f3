# @package _global_
# The `make run` default: a real APF run of a few minutes that shows learning.
defaults:
  - override /action: apf
budget_physics_steps: 400000
eval:
  every_physics_steps: 100000
  at_start: true
