# @package _global_
# PA-RL: the policy shapes an artificial potential field (parl/interfaces/apf.py). Its fields, defaults,
# ranges and docs are APFConfig's (the paper's: N = 2 Gaussians + 1 linear
# attractor, w1 in [0.20, 0.80], g_v 0.3 m/s, 2 s decisions, 100 Hz field, the bounded reference
# sat(v_max) + lead l_max, Sec. Motion Planning and Control). Only what the interface computes
# itself is set here: the per-Gaussian ranges of the paper's table.
defaults:
  - /declared/action/apf@action
  - _self_

action:
  gaussian_weight_ranges: [[0.0, 0.12], [0.0, 0.12]]   # w2, w3 (paper); one pair per Gaussian
  gaussian_sigma_ranges_mm: [[20.0, 80.0], [8.0, 30.0]]  # sigma2, sigma3 in mm (paper); one pair per Gaussian
