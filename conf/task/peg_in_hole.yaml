# @package env.task
# The paper's peg-in-hole task (parl.tasks.peg_in_hole): a 20 mm peg into a 23.6 mm blind hole.
# A task group file fills env.task; `name` (default peg_in_hole) or `cls` picks the task class
# (docs/adding_a_task.md). The block's geometry fields (radial_clearance, chamfer, hole_depth)
# keep their defaults (parl.tasks.peg_in_hole.rules.TaskConfig) here; task=peg_in_hole_tight sets them.
defaults:
  - /declared/task/peg_in_hole@_here_   # the task's fields and defaults: its config class (parl.config_schema)
  - _self_

