"""Surface following under a normal-force band: the in-tree example of a task that is not an
insertion. A probe with a spherical tip slides along a straight path across a plate whose pose is
uncertain (offset, height, tilt) while keeping the measured normal force inside a band.

rules.py (config, reward; numpy only), target.py (the moving target from the robot's own state
and the robot-state observer built on it; numpy only, what the robot runtime imports), kernel.py
(the compiled per-tick rule: progress along the path, the band, the moving target, success and
abort), scene.py (plate and probe as MJCF),
task.py (SurfaceFollowingTask, the parl.tasks.base.Task, and its evaluation metrics)."""
