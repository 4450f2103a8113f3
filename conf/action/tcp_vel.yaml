# @package _global_
# TCP-Vel baseline: peg-tip velocity command at 62.5 Hz (parl/interfaces/tcp_vel.py). Its fields
# and defaults are TCPVelInterface's constructor's: 0.03 m/s per component, ||v|| <= env.bounds.v_max
# (the paper's bound) + workspace X, no lead bound, 16 ms decisions.
defaults:
  - /declared/action/tcp_vel@action
  - _self_

# Restated on purpose (tests/test_config_defaults_once.py checks them equal to the constructor's):
# the comparison's factors, which the held-out report reads from here (it loads no interface code).
action:
  reference_bounds: [v_max]
  decision_period: 0.016
