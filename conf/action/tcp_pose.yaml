# @package _global_
# TCP-Pose baseline: Cartesian position increment at 62.5 Hz (parl/interfaces/tcp_pose.py). Its
# fields, defaults, ranges and docs are TCPPoseConfig's: +-2 mm per component per decision (paper), its own
# bounds only (the action box and the workspace X), 16 ms decisions.
defaults:
  - /declared/action/tcp_pose@action
  - _self_
