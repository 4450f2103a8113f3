"""The F/T sensor's axes: re-expressing a robot's wrench in the frame the policy was trained on.

The contract's wrench is in the sensor frame (z along the tool, pressing down reads +f_z), but a
sensor's x and y axes are wherever it was mounted, and a policy learns the lateral force and
torque components in its training sensor's axes. parl's Panda scene mounts the sensor rotated 135
degrees about the flange axis; franky's EE frame (the FR3 cell's sensor, and the frame of a stock
Franka's K_F_ext_hat_K) is rotated otherwise: at the tasks' start posture the two differ by a
quarter turn (90 degrees) about the tool axis, so a friction force along the path read as a force
across it, and a policy that slid along a plate in training stalled on the
FR3 cell (docs/results/franky/transfer).

Axes are a 3x3 rotation R whose columns are the sensor's x, y, z axes in the task frame while the
tool holds its start orientation (what both the training controller and a robot's impedance law
hold): a vector with sensor components v_s has task components R v_s. policy.json
observation.sensor_axes is the training sensor's (parl.export, from the simulator at the start
posture); a robot adapter declares its own as `sensor_axes`. The runtime then feeds the policy
P^T R_robot f and P^T R_robot tau: the reading a sensor mounted as in training would give.
"""
from __future__ import annotations

import numpy as np

# The training sensor's axes of every parl export written before policy.json stated them: parl's
# Panda scene (sensor body at 135 degrees about the flange z, parl.sim.robot_scene) at the start
# posture every task solves for the tool pointing down, as the simulator computes it (sensor x
# along -y, y along -x, z down, 1e-4 rad off exact; tests/test_sensor_frame.py checks it against
# the simulator for each task parl ships), so parl's own simulated robot gets its wrench untouched.
PARL_PANDA_SENSOR_AXES = np.array([[-9.819831711821436e-05, -0.9999999951785442, 1.4579878571337527e-12],
                                   [-0.9999999951785442, 9.819831711821436e-05, -1.0097419586828951e-28],
                                   [-1.4317195394925065e-16, -1.4579878501041301e-12, -0.9999999999999989]])
ORTHONORMAL_TOL = 1e-6
SAME_TOL = 1e-9


def sensor_axes(value, field: str) -> np.ndarray:
    """value as a proper rotation (3x3 finite, orthonormal within ORTHONORMAL_TOL, det +1);
    ValueError naming `field` otherwise."""
    try:
        R = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        R = None
    if R is None or R.shape != (3, 3) or not np.all(np.isfinite(R)):
        raise ValueError(f"{field}={np.asarray(value, dtype=object).tolist()!r}: allowed: a 3x3 rotation "
                         "(columns: the sensor's x, y, z axes in the task frame)")
    err = float(np.abs(R.T @ R - np.eye(3)).max())
    if err > ORTHONORMAL_TOL or np.linalg.det(R) < 0:
        raise ValueError(f"{field}: not a proper rotation (|R^T R - I| = {err:.2g}, det {np.linalg.det(R):+.3f}); "
                         f"allowed: orthonormal within {ORTHONORMAL_TOL:g} with det +1")
    return R


class WrenchFrame:
    """The map from a robot's sensor axes to the policy's: `apply(wrench)` -> the wrench the
    training sensor would read. `identity` where the two agree within SAME_TOL (then the wrench
    passes through untouched, bit for bit) or the robot states no axes (the contract's reading
    before sensor axes were declared: a sensor mounted as in training)."""

    def __init__(self, policy_axes: np.ndarray, robot_axes=None):
        self.policy_axes = np.asarray(policy_axes, dtype=np.float64)
        self.robot_axes = None if robot_axes is None else sensor_axes(robot_axes, "robot sensor_axes")
        M = None if self.robot_axes is None else self.policy_axes.T @ self.robot_axes
        self.matrix = None if M is None or np.abs(M - np.eye(3)).max() <= SAME_TOL else M

    @property
    def identity(self) -> bool:
        return self.matrix is None

    def apply(self, wrench: np.ndarray) -> np.ndarray:
        if self.matrix is None:
            return wrench
        w = np.asarray(wrench, dtype=np.float64)
        return np.concatenate([self.matrix @ w[:3], self.matrix @ w[3:6]])
