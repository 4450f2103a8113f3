# @package _global_
# The comparison that fits one sitting on 2 cores (docs/results): every method gets the same
# 5e5 physics steps (1/10 of the paper's budget; ~17 min per baseline run, which makes one SAC
# update per 16 ms decision), and every method's tuned warm-up is scaled by the same 1/10 so
# that learning starts at the same fraction of the run as in the paper (APF: 89 of 250
# decisions; baselines: 3,000 of 31,250). Evaluation as in the paper: every 2.5e5 steps + start.
budget_physics_steps: 500000
algo:
  warmup_scale: 0.1
eval:
  every_physics_steps: 250000
  at_start: true
