# @package _global_
# TCP-Pose baseline: Cartesian position increment at 62.5 Hz (parl/interfaces/tcp_pose.py). Its
# fields and defaults are its constructor's: +-2 mm per component per decision (paper), its own
# bounds only (the action box and the workspace X), 16 ms decisions.
defaults:
  - /declared/action/tcp_pose@action
  - _self_

# Restated on purpose (tests/test_config_defaults_once.py checks them equal to the constructor's):
# the comparison's factors, which the held-out report reads from here (it loads no interface code).
action:
  reference_bounds: []
  decision_period: 0.016
