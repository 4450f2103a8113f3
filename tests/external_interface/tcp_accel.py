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

import numpy as np

from parl.interfaces.tcp_vel import MotionCommandInterface


class TCPAccelInterface(MotionCommandInterface):
    reference_bounds = ("v_max",)   # ||v|| <= env.bounds.v_max and X
    expected_obs_dim = 15           # goal_rel 3 + wrench 6 + tcp_vel 3 + prev_action 3
    expected_action_dim = 3

    def __init__(self, max_accel: float = 0.5, max_speed: float = 0.03, decision_period: float = 0.016,
                 physics_dt: float = 0.001):
        super().__init__(*self.symmetric_box("action.max_accel", max_accel, "m/s^2"), decision_period, physics_dt)
        if not (np.isfinite(max_speed) and max_speed > 0):
            raise ValueError(f"action.max_speed={max_speed}: must be finite and > 0 (m/s)")
        self.max_speed = float(max_speed)
        self.velocity = np.zeros(3)

    def reset(self, ctx) -> None:
        super().reset(ctx)
        self.velocity = np.zeros(3)

    def begin_decision(self, action, ctx) -> None:
        super().begin_decision(action, ctx)
        self.velocity = np.clip(self.velocity + self.action * self.decision_period, -self.max_speed, self.max_speed)

    def desired_velocity(self, p_c, v_c, ctx) -> np.ndarray:
        return self.velocity
