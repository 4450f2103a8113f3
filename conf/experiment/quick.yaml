# @package _global_
# The `make run` default (with the default action=apf): the paper's PA-RL training protocol
# (5e6 physics steps, 888 warm-up decisions) with a sparser evaluation (every 1e6 steps instead
# of 2.5e5). PA-RL makes one decision per 2 s, so this is ~2,500 decisions: about 4-5 minutes on
# a free core of this class of machine (docs/performance.md), 14-15 min measured while three other
# jobs shared the two cores. A shorter budget does not show learning: in the three runs in
# docs/results/apf_full_budget, eval success first rose above 0 at 4e6 steps.
budget_physics_steps: 5000000
eval:
  every_physics_steps: 1000000
  at_start: true
