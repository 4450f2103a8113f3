# The robot side of the simulated world (parl/sim): the impedance controller (env.controller:
# parl.sim.impedance.ImpedanceGains), the reference bounds (env.bounds:
# parl.control.reference.ReferenceBounds; which of v_max / l_max an interface obeys is its
# action.reference_bounds) and the observation scales (env.obs_scale: parl.tasks.base.ObsScale).
# Their defaults are those dataclasses'; the task's own fields are conf/task/ (env.task).
{}
