# @package env.task
# Surface following under a normal-force band (parl.tasks.surface_following): slide the probe's
# spherical tip along an 80 mm straight path across a plate of uncertain pose, the normal force
# in [force_low, force_high]. Every key is a field of SurfaceFollowingConfig (its comments have
# the units); docs/results/surface_following.md has the first small-budget comparison on it.
defaults:
  - /declared/task/surface_following@_here_   # the task's fields and defaults: its config class (parl.config_schema)
  - _self_

name: surface_following
