# @package _global_
# Equal simulated time: 5x10^6 physics steps (5000 s at 1 kHz) per method, the former default
# reading of "5x10^6 environment steps" (SPEC-NOTES 1). PA-RL then makes ~2.5k decisions (888 of
# them random warm-up, ~1.6k gradient steps, its 6x10^4 buffer never fills); a baseline ~312k.
# Evaluation every 2.5x10^5 physics steps and at the start (21 evaluations).
budget:
  unit: physics_steps
  amount: 5000000
eval:
  every: 250000
  at_start: true
