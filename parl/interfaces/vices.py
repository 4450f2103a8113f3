"""VICES-style variable impedance: position increment + translational stiffness + damping ratio.

Physical action (9): delta in [-2, 2] mm (as TCP-Pose), stiffness K in [200,200,250]-[800,800,900]
N/m, damping ratio zeta in [0.70,0.70,0.80]-[1.60,1.60,1.85]; D = 2 zeta sqrt(K m_eff) with the
controller's effective mass. Rotational impedance stays fixed. As TCP-Pose, the increment moves
the target (x_d <- proj_X(x_d + delta) per decision) with no v_max or l_max unless
`action.reference_bounds` names them: the spring force is then K (x_d - p), bounded by the
torque limits rather than by K * l_max.
Observations: goal_rel, wrench, tip velocity, previous action, normalized K and zeta -> 27.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from parl.config_fields import POSITIVE, setting
from parl.interfaces.base import decision_period_setting, normalized, register
from parl.interfaces.tcp_pose import MAX_INCREMENT_DOC
from parl.interfaces.tcp_vel import MotionCommandInterface

if TYPE_CHECKING:   # annotations only: the numpy laws import no torch
    import torch


@dataclass
class VICESConfig:
    """`action` fields of VICES (action=vices): the increment, then the per-axis (x, y, z) ranges of
    the stiffness and damping ratio the policy sets each decision."""
    max_increment: float = setting(0.002, MAX_INCREMENT_DOC, POSITIVE)
    stiffness_low: tuple[float, float, float] = setting((200.0, 200.0, 250.0), "lowest translational stiffness K "
                                                        "the policy may set, per axis, N/m (paper)", POSITIVE)
    stiffness_high: tuple[float, float, float] = setting((800.0, 800.0, 900.0), "highest translational stiffness K, "
                                                         "per axis, N/m (paper)", POSITIVE)
    damping_low: tuple[float, float, float] = setting((0.70, 0.70, 0.80), "lowest damping ratio zeta, per axis "
                                                      "(D = 2 zeta sqrt(K m_eff); paper)", POSITIVE)
    damping_high: tuple[float, float, float] = setting((1.60, 1.60, 1.85), "highest damping ratio zeta, per axis "
                                                       "(paper)", POSITIVE)
    decision_period: float = decision_period_setting(0.016)


@register("vices")
class VICESInterface(MotionCommandInterface):
    obs_keys = ("goal_rel", "wrench", "tcp_vel", "prev_action", "stiffness", "damping_ratio")
    reference_bounds = ()     # +-2 mm per component per decision (the action box) and X only
    expected_obs_dim = 27      # goal_rel 3 + wrench 6 + tcp_vel 3 + prev_action 9 + stiffness 3 + damping_ratio 3
    expected_action_dim = 9    # increment 3 + stiffness 3 + damping ratio 3
    variable_impedance = True  # sets K and D per decision: the runtime commands them
    config_cls = VICESConfig

    def __init__(self, physics_dt: float = 0.001, **fields):
        c = self.configure(fields)
        inc_low, inc_high = self.symmetric_box("action.max_increment", c.max_increment, "m")
        for name in ("stiffness_low", "stiffness_high", "damping_low", "damping_high"):
            if np.shape(getattr(c, name)) != (3,):
                raise ValueError(f"action.{name}={list(getattr(c, name))}: allowed: 3 values (x, y, z)")
        low = np.concatenate([inc_low, c.stiffness_low, c.damping_low])
        high = np.concatenate([inc_high, c.stiffness_high, c.damping_high])
        super().__init__(low, high, c.decision_period, physics_dt)

    def begin_decision(self, action, ctx) -> None:
        super().begin_decision(action, ctx)
        ctx.gains.set(self.action[3:6], self.action[6:9])

    def reset(self, ctx) -> None:
        super().reset(ctx)
        ctx.gains.set(self.action[3:6], self.action[6:9])

    def desired_velocity(self, p_c, v_c, ctx) -> np.ndarray:
        return self.action[:3] / self.decision_period

    def extra_observation_dims(self) -> dict[str, int]:
        return {"prev_action": 9, "stiffness": 3, "damping_ratio": 3}

    def extra_observations(self, last_action: torch.Tensor) -> dict[str, torch.Tensor]:
        norm = normalized(last_action, self.low, self.high)
        return {"prev_action": norm, "stiffness": norm[..., 3:6], "damping_ratio": norm[..., 6:9]}

    def describe_observation(self, key: str) -> dict:
        own = {"stiffness": "prev_action[3:6] (normalized stiffness K now applied)",
               "damping_ratio": "prev_action[6:9] (normalized damping ratio now applied)"}
        return {"definition": own[key]} if key in own else super().describe_observation(key)
