# @package _global_
# TCP-Vel baseline: peg-tip velocity command at 62.5 Hz (parl/interfaces/tcp_vel.py). Its fields,
# defaults, ranges and docs are TCPVelConfig's: 0.03 m/s per component, ||v|| <= env.bounds.v_max
# (the paper's bound) + workspace X, no lead bound, 16 ms decisions.
defaults:
  - /declared/action/tcp_vel@action
  - _self_
