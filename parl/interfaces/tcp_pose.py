"""TCP-Pose baseline: the policy commands a Cartesian position increment at 62.5 Hz.

Physical action: delta in [-2, 2] mm per component. The increment is spread over the decision
(xdot_des = delta / T_decision) so the same bounded reference (v_max, l_max, workspace) applies
to it as to every other interface.
Observations: goal_rel, wrench, tip velocity, previous action (normalized) -> 15.
"""
from __future__ import annotations

import numpy as np

from parl.interfaces.base import register
from parl.interfaces.tcp_vel import MotionCommandInterface


@register("tcp_pose")
class TCPPoseInterface(MotionCommandInterface):
    def __init__(self, max_increment: float = 0.002, decision_period: float = 0.016, physics_dt: float = 0.001):
        super().__init__(*self.symmetric_box("action.max_increment", max_increment, "m"), decision_period,
                         physics_dt)

    def desired_velocity(self, p_c, v_c, sim) -> np.ndarray:
        return self.action[:3] / self.decision_period
