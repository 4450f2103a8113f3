# @package _global_
# Seconds-long run for tests: tiny budget, tiny buffers, short episodes, one small evaluation.
budget_physics_steps: 6000
env:
  task:
    timeout: 2.0
    success_hold: 0.5
algo:
  warmup_decisions: 8
  batch_size: 16
  buffer_size: 1000
  hidden_sizes: [32, 32]
eval:
  grid_mm: [0.0]
  trials: 1
  every_physics_steps: 3000
logger:
  backend: none
progress: false
