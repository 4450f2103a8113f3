# @package _global_
# PA-RL: the policy shapes an artificial potential field (parl/interfaces/apf.py). Its fields and
# their defaults are APFInterface's constructor's (the paper's: N = 2 Gaussians + 1 linear
# attractor, w1 in [0.20, 0.80], g_v 0.3 m/s, 2 s decisions, 100 Hz field, the bounded reference
# sat(v_max) + lead l_max, Sec. Motion Planning and Control). Only what the constructor computes
# itself is set here: the per-Gaussian ranges of the paper's table.
defaults:
  - /declared/action/apf@action
  - _self_

# Restated on purpose (tests/test_config_defaults_once.py checks them equal to the constructor's):
# the comparison's factors, which the held-out report reads from here (it loads no interface code).
action:
  reference_bounds: [v_max, l_max]
  decision_period: 2.0
  gaussian_weight_ranges: [[0.0, 0.12], [0.0, 0.12]]   # w2, w3 (paper); one pair per Gaussian
  gaussian_sigma_ranges_mm: [[20.0, 80.0], [8.0, 30.0]]  # sigma2, sigma3 in mm (paper); one pair per Gaussian
