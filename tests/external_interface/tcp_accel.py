"""TCP-Accel: the policy commands the peg-tip acceleration at 62.5 Hz -- an action interface
defined outside parl (docs/adding_an_interface.md walks through it; tests/test_external_interface.py
trains, exports and deploys it without touching a parl file).

Physical action: a in [-max_accel, max_accel]^3 (m/s^2). Each decision integrates it into the
commanded velocity, v <- clip(v + a T, -max_speed, max_speed) per component (T the decision
period), from rest at every episode start; the bounded reference then saturates ||v|| at
env.bounds.v_max and keeps the target in the workspace X (as TCP-Vel, no lead bound).
Observations: goal_rel, wrench, tip velocity (which tracks v), previous action (normalized) -> 15.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from parl.config_fields import POSITIVE, setting
from parl.interfaces.base import decision_period_setting
from parl.interfaces.tcp_vel import MotionCommandInterface


@dataclass
class TCPAccelConfig:
    """Its `action` fields: default, type, range and doc of each, in one place."""
    max_accel: float = setting(0.5, "the action box: commanded tip acceleration per component, m/s^2", POSITIVE)
    max_speed: float = setting(0.03, "the commanded velocity's clip per component, m/s", POSITIVE)
    decision_period: float = decision_period_setting(0.016)


class TCPAccelInterface(MotionCommandInterface):
    reference_bounds = ("v_max",)   # ||v|| <= env.bounds.v_max and X
    expected_obs_dim = 15           # goal_rel 3 + wrench 6 + tcp_vel 3 + prev_action 3
    expected_action_dim = 3
    config_cls = TCPAccelConfig

    def __init__(self, physics_dt: float = 0.001, **fields):
        c = self.configure(fields)   # unknown fields, types and ranges: ValueError naming action.<field>
        super().__init__(*self.symmetric_box("action.max_accel", c.max_accel, "m/s^2"), c.decision_period, physics_dt)
        self.max_speed = float(c.max_speed)
        self.velocity = np.zeros(3)

    def reset(self, ctx) -> None:
        super().reset(ctx)
        self.velocity = np.zeros(3)

    def begin_decision(self, action, ctx) -> None:
        super().begin_decision(action, ctx)
        self.velocity = np.clip(self.velocity + self.action * self.decision_period, -self.max_speed, self.max_speed)

    def desired_velocity(self, p_c, v_c, ctx) -> np.ndarray:
        return self.velocity
