# @package _global_
# VICES-style variable impedance at 62.5 Hz (parl/interfaces/vices.py). Its fields and defaults
# are its constructor's: +-2 mm per component per decision, stiffness [200, 800] x [200, 800] x
# [250, 900] N/m and damping ratio [0.70, 1.60] x [0.70, 1.60] x [0.80, 1.85] (paper), its own
# bounds only (no v_max, no l_max) + workspace X, 16 ms decisions.
defaults:
  - /declared/action/vices@action
  - _self_

# Restated on purpose (tests/test_config_defaults_once.py checks them equal to the constructor's):
# the comparison's factors, which the held-out report reads from here (it loads no interface code).
action:
  reference_bounds: []
  decision_period: 0.016
