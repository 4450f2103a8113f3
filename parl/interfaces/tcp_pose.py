"""TCP-Pose baseline: the policy commands a Cartesian position increment at 62.5 Hz.

Physical action: delta in [-2, 2] mm per component, an increment of the impedance target:
x_d <- proj_X(x_d + delta) per decision (paper Sec. Action Space: "each component constrained to
[-2, 2] mm"). Its own bounds are the action box and the workspace X; v_max and l_max (the APF
module's bounded reference) do not apply unless `action.reference_bounds` names them (the
`shared_reference` ablation). The increment is written as a velocity held over the decision
(xdot_des = delta / T_decision): with `env.bounds.integration: tick` the target moves by
delta / 16 per 1 ms tick, with `update` it jumps by delta once per decision.
Observations: goal_rel, wrench, tip velocity, previous action (normalized) -> 15.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from parl.config_fields import POSITIVE, setting
from parl.interfaces.base import decision_period_setting, register
from parl.interfaces.tcp_vel import MotionCommandInterface

MAX_INCREMENT_DOC = ("the action box: target increment per component per decision in [-max_increment, "
                     "max_increment], m (paper: [-2, 2] mm)")


@dataclass
class TCPPoseConfig:
    """`action` fields of TCP-Pose (action=tcp_pose)."""
    max_increment: float = setting(0.002, MAX_INCREMENT_DOC, POSITIVE)
    decision_period: float = decision_period_setting(0.016)


@register("tcp_pose")
class TCPPoseInterface(MotionCommandInterface):
    reference_bounds = ()     # +-2 mm per component per decision (the action box) and X only
    expected_obs_dim = 15      # goal_rel 3 + wrench 6 + tcp_vel 3 + prev_action 3
    expected_action_dim = 3
    config_cls = TCPPoseConfig

    def __init__(self, physics_dt: float = 0.001, **fields):
        c = self.configure(fields)
        super().__init__(*self.symmetric_box("action.max_increment", c.max_increment, "m"), c.decision_period,
                         physics_dt)

    def desired_velocity(self, p_c, v_c, ctx) -> np.ndarray:
        return self.action[:3] / self.decision_period
