# @package _global_
# The `make run` default (with the default action=apf): PA-RL with its tuned settings (888 warm-up
# decisions, 6x10^4 buffer) for 3,000 decisions (6x10^6 physics steps), evaluated at the start and
# every 500 decisions (7 evaluations). Chosen to show PA-RL learning within ~10 minutes of one
# core: a PA-RL decision costs ~2000 physics steps at ~24k/s (docs/performance.md; ~15k/s measured
# while other jobs shared the cores) plus one SAC update (~37/s), i.e. ~0.11 s, so 3,000 decisions
# are ~5.5 min plus ~2.5 min of evaluation (27 episodes of <= 20 s each, 7 times). Evidence that
# this is enough to see learning: the three 5x10^6-physics-step runs in docs/results/apf_full_budget
# (~2,500 decisions each, same settings) first rose above 0 eval success at ~2,000 decisions and
# ended at 51 % mean. A PA-RL preset: a baseline's 30,000 warm-up decisions do not fit (rejected).
budget:
  unit: decisions
  amount: 3000
eval:
  every: 500
  at_start: true
