"""PA-RL: the policy shapes an artificial potential field (1 linear + N Gaussian attractors).

Physical action (5N+4): attractor offsets from the estimated goal (3(N+1), m, in the
goal-relative envelope), weights (N+1), Gaussian sigmas (N, m). Parameters are held for one
decision (2 s) while the field is re-evaluated at 100 Hz at the current peg tip:
xdot_des = g_v F_APF(p_c), then saturated (v_max), integrated and constrained (lead l_max, X) by
the bounded reference of the APF module (paper Sec. Motion Planning and Control). Between two
evaluations the latest xdot_d is integrated at every 1 ms control tick (default,
`env.bounds.integration: tick`) or applied as one 10 ms jump (`update`).
Observations: goal_rel, wrench, and the offsets now applied (normalized by length_scale).
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from parl.control.apf import (DEFAULT_EPS_MM, DEFAULT_LENGTH_SCALE, DEFAULT_VELOCITY_GAIN, APFDecoder, APFParams,
                              apf_velocity, default_gaussian_ranges)
from parl.interfaces.base import ActionInterface, period_to_steps, register

if TYPE_CHECKING:   # annotations only: the numpy laws import no torch
    import torch


@register("apf")
class APFInterface(ActionInterface):
    obs_keys = ("goal_rel", "wrench", "apf_offsets")
    expected_obs_dim = 18      # goal_rel 3 + wrench 6 + 3 offsets of (1 + 2 Gaussians)
    expected_action_dim = 14   # 5 N + 4 with the default N = 2 Gaussians

    def __init__(self, num_gaussians: int = 2, offset_low=(-0.05, -0.05, -0.01), offset_high=(0.05, 0.05, 0.06),
                 linear_weight_range=(0.20, 0.80), gaussian_weight_ranges=None, gaussian_sigma_ranges_mm=None,
                 velocity_gain: float = DEFAULT_VELOCITY_GAIN, length_scale: float = DEFAULT_LENGTH_SCALE,
                 eps_mm: float = DEFAULT_EPS_MM, decision_period: float = 2.0, reference_period: float = 0.01,
                 physics_dt: float = 0.001, eps: float | None = None):
        """eps_mm: the Gaussian terms' regularization length (mm; parl.control.apf "eps"): within
        about eps_mm of a Gaussian centre the field falls linearly to 0 instead of keeping its full
        magnitude up to the centre. eps: the same in normalized units (eps_mm / 1000 /
        length_scale), the field used before issue #13 (1e-6); when given it overrides eps_mm."""
        if gaussian_weight_ranges is None or gaussian_sigma_ranges_mm is None:
            w, s = default_gaussian_ranges(int(num_gaussians))
            gaussian_weight_ranges = w if gaussian_weight_ranges is None else gaussian_weight_ranges
            gaussian_sigma_ranges_mm = s if gaussian_sigma_ranges_mm is None else gaussian_sigma_ranges_mm
        self.decoder = APFDecoder(int(num_gaussians), offset_low, offset_high, linear_weight_range,
                                  [tuple(r) for r in gaussian_weight_ranges], [tuple(r) for r in gaussian_sigma_ranges_mm])
        self.N = int(num_gaussians)
        for name, v in [("velocity_gain", velocity_gain), ("length_scale", length_scale), ("eps_mm", eps_mm)]:
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"action.{name}={v}: must be finite and > 0")
        if eps is not None and not (np.isfinite(eps) and eps > 0):
            raise ValueError(f"action.eps={eps}: must be finite and > 0 (normalized units), or null")
        self.gain, self.length_scale = float(velocity_gain), float(length_scale)
        self.eps_mm = float(eps_mm) if eps is None else float(eps) * self.length_scale * 1000.0
        self.eps = float(eps) if eps is not None else self.eps_mm / 1000.0 / self.length_scale   # normalized
        self.decision_steps = period_to_steps("action.decision_period", decision_period, physics_dt)
        self.ref_every = period_to_steps("action.reference_period", reference_period, physics_dt)
        # Physical bounds: the decoder's affine map of -1 and +1.
        n = self.decoder.action_dim
        self.low = _flat(self.decoder.decode(-np.ones(n)))
        self.high = _flat(self.decoder.decode(np.ones(n)))
        self.params: APFParams | None = None

    def initial_action(self) -> np.ndarray:
        # Documented initial state (reading R6): all attractors at the estimated goal, mid weights/sigmas.
        a = 0.5 * (self.low + self.high)
        a[: 3 * (self.N + 1)] = 0.0
        return a

    def to_params(self, action: np.ndarray) -> APFParams:
        k = 3 * (self.N + 1)
        return APFParams(offsets=action[:k].reshape(self.N + 1, 3), weights=action[k:k + self.N + 1],
                         sigmas=action[k + self.N + 1:])

    def begin_decision(self, action, ctx) -> None:
        super().begin_decision(action, ctx)
        self.params = self.to_params(self.action)

    def reset(self, ctx) -> None:
        super().reset(ctx)
        self.params = self.to_params(self.action)

    def desired_velocity(self, p_c, v_c, ctx) -> np.ndarray:
        return apf_velocity(p_c, ctx.goal_hat, self.params, self.gain, self.length_scale, self.eps)

    def extra_observation_dims(self) -> dict[str, int]:
        return {"apf_offsets": 3 * (self.N + 1)}

    def extra_observations(self, last_action: torch.Tensor) -> dict[str, torch.Tensor]:
        return {"apf_offsets": last_action[..., : 3 * (self.N + 1)] / self.length_scale}

    def describe_observation(self, key: str) -> dict:
        return {"definition": "last_action[0:3(N+1)] / action.length_scale (attractor offsets now applied, "
                              "m -> normalized)", "scale": self.length_scale}


def _flat(p: APFParams) -> np.ndarray:
    return np.concatenate([np.asarray(p.offsets, dtype=float).ravel(), np.asarray(p.weights, dtype=float),
                           np.asarray(p.sigmas, dtype=float)])

