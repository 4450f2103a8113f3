# @package _global_
# VICES-style variable impedance at 62.5 Hz (parl/interfaces/vices.py). Its fields, defaults,
# ranges and docs are VICESConfig's: +-2 mm per component per decision, stiffness [200, 800] x [200, 800] x
# [250, 900] N/m and damping ratio [0.70, 1.60] x [0.70, 1.60] x [0.80, 1.85] (paper), its own
# bounds only (no v_max, no l_max) + workspace X, 16 ms decisions.
defaults:
  - /declared/action/vices@action
  - _self_
