# @package _global_
# The same number of policy decisions for every method, the largest that lets the 12-run sweep
# (4 methods x 3 seeds) run in one sitting here with 2 jobs (hydra/launcher=local2):
#   python -m parl.main -m experiment=equal_decisions action=apf,tcp_vel,tcp_pose,vices seed=0,1,2 \
#       hydra/launcher=local2 logger=csv progress=false hydra.sweep.dir=outputs/multirun/equal_decisions
# 4x10^4 decisions, evaluated at the start and every 2,000 decisions (21 evaluations).
# Estimate and its basis (rates on this 2-core machine: SAC update, batch 256, 2x256, ~37/s on a
# free core, 25/s measured with ~3 jobs on the 2 cores; APF physics ~24k steps/s free, ~15k/s
# loaded; an evaluation is 27 episodes of <= 20 s = <= 5.4x10^5 physics steps):
#   PA-RL: 4x10^4 x 2000 = 8x10^7 physics steps (~55 min) + 4x10^4 updates (~18 min) + 21 evals
#          (~8 min): ~1.3 h per seed on a free core.
#   each baseline: 6.4x10^5 physics steps (< 1 min) + 1x10^4 updates (~5 min; its tuned warm-up
#          is 3x10^4 of the 4x10^4 decisions) + 21 evals with 1250 policy calls per episode
#          (~12 min): ~0.3 h per seed.
#   12 runs: 3 x 1.3 h + 9 x 0.3 h = ~6.6 job-hours, ~3.5-4 h with 2 jobs at a time (more while
#   other jobs share the cores). The sweep resumes when rerun with the same command and
#   hydra.sweep.dir (README, "Sweeps"), so it can also span several sittings.
# Warm-ups stay the paper's tuned values (algo.warmup_scale 1): PA-RL's 888 are 2 % of the run and
# its 6x10^4 buffer fills; the baselines' 3x10^4 are 75 % of theirs. algo.warmup_scale=<f> scales
# every method's warm-up alike (as the earlier 5x10^5-physics-step comparison did with 0.1).
budget:
  unit: decisions
  amount: 40000
eval:
  every: 2000
  at_start: true
