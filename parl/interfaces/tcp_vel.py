"""TCP-Vel baseline: the policy commands the peg-tip velocity directly at 62.5 Hz.

Physical action: v in [-max_speed, max_speed]^3 (m/s); the reference then enforces
||v|| <= env.bounds.v_max = 0.03 m/s (the paper's bound, Sec. Action Space) and the workspace X,
and integrates it (per 1 ms tick by default, `env.bounds.integration`). The lead bound l_max
belongs to the APF module and does not apply unless `action.reference_bounds` names it.
Observations: goal_rel, wrench, tip velocity, previous action (normalized) -> 15.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from parl.config_fields import POSITIVE, setting
from parl.interfaces.base import ActionInterface, decision_period_setting, normalized, period_to_steps, register

if TYPE_CHECKING:   # annotations only: the numpy laws import no torch
    import torch


class MotionCommandInterface(ActionInterface):
    """Shared shape of the three 62.5 Hz baselines: one reference update per decision (the
    command is held over the decision and integrated per tick or applied at once,
    `env.bounds.integration`)."""

    obs_keys = ("goal_rel", "wrench", "tcp_vel", "prev_action")

    def __init__(self, low, high, decision_period: float = 0.016, physics_dt: float = 0.001):
        self.low = np.asarray(low, dtype=float)
        self.high = np.asarray(high, dtype=float)
        if self.low.shape != self.high.shape or np.any(~np.isfinite(self.low)) or np.any(self.low >= self.high):
            raise ValueError(f"action bounds low={self.low.tolist()} high={self.high.tolist()}: need finite low < high")
        self.decision_steps = period_to_steps("action.decision_period", decision_period, physics_dt)
        self.ref_every = self.decision_steps
        self.decision_period = self.decision_steps * physics_dt

    @staticmethod
    def symmetric_box(name: str, limit: float, unit: str) -> tuple[np.ndarray, np.ndarray]:
        """[-limit, limit]^3, with a clear error for a non-positive limit."""
        if not (np.isfinite(limit) and limit > 0):
            raise ValueError(f"{name}={limit}: must be finite and > 0 ({unit})")
        return -limit * np.ones(3), limit * np.ones(3)

    def initial_action(self) -> np.ndarray:
        a = 0.5 * (self.low + self.high)
        a[:3] = 0.0   # motion part at rest
        return a

    def extra_observation_dims(self) -> dict[str, int]:
        return {"prev_action": self.action_dim}

    def extra_observations(self, last_action: torch.Tensor) -> dict[str, torch.Tensor]:
        return {"prev_action": normalized(last_action, self.low, self.high)}

    def describe_observation(self, key: str) -> dict:
        if key == "prev_action":
            return {"definition": "2 (last_action - low) / (high - low) - 1 (the physical action now applied, "
                                  "normalized)"}
        return super().describe_observation(key)


@dataclass
class TCPVelConfig:
    """`action` fields of TCP-Vel (action=tcp_vel)."""
    max_speed: float = setting(0.03, "the action box: commanded tip velocity per component in [-max_speed, "
                               "max_speed], m/s (paper: 0.03; env.bounds.v_max then bounds its norm)", POSITIVE)
    decision_period: float = decision_period_setting(0.016)


@register("tcp_vel")
class TCPVelInterface(MotionCommandInterface):
    reference_bounds = ("v_max",)   # ||v|| <= 0.03 m/s and X
    expected_obs_dim = 15      # goal_rel 3 + wrench 6 + tcp_vel 3 + prev_action 3
    expected_action_dim = 3
    config_cls = TCPVelConfig

    def __init__(self, physics_dt: float = 0.001, **fields):
        c = self.configure(fields)
        super().__init__(*self.symmetric_box("action.max_speed", c.max_speed, "m/s"), c.decision_period, physics_dt)

    def desired_velocity(self, p_c, v_c, ctx) -> np.ndarray:
        return self.action
