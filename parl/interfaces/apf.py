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

from dataclasses import dataclass
from typing import TYPE_CHECKING, List, Optional

import numpy as np

from parl.config_fields import NON_NEGATIVE, POSITIVE, Range, setting
from parl.control.apf import (DEFAULT_EPS_MM, DEFAULT_LENGTH_SCALE, DEFAULT_VELOCITY_GAIN, APFDecoder, APFParams,
                              apf_velocity, default_gaussian_ranges)
from parl.interfaces.base import ActionInterface, decision_period_setting, period_to_steps, register

if TYPE_CHECKING:   # annotations only: the numpy laws import no torch
    import torch


@dataclass
class APFConfig:
    """`action` fields of PA-RL (action=apf): the field's attractors and the ranges the policy's
    action spans (paper Sec. Motion Planning and Control and its parameter table)."""
    num_gaussians: int = setting(2, "N Gaussian attractors beside the linear one: the action has 5 N + 4 entries "
                                 "(paper: 2)", Range(0, 64))
    offset_low: tuple[float, float, float] = setting((-0.05, -0.05, -0.01), "lowest attractor offset from the "
                                                     "estimated goal, per axis (x, y, z), m", Range())
    offset_high: tuple[float, float, float] = setting((0.05, 0.05, 0.06), "highest attractor offset from the "
                                                      "estimated goal, per axis, m", Range())
    linear_weight_range: tuple[float, float] = setting((0.20, 0.80), "[low, high] of the linear attractor's weight "
                                                       "w1 (paper)", NON_NEGATIVE)
    gaussian_weight_ranges: Optional[List[List[float]]] = setting(None, "[low, high] of each Gaussian's weight, "
                                                                  "one pair per Gaussian; null: computed from "
                                                                  "num_gaussians (each [0, 0.12], the paper's)",
                                                                  NON_NEGATIVE)
    gaussian_sigma_ranges_mm: Optional[List[List[float]]] = setting(None, "[low, high] of each Gaussian's width "
                                                                    "sigma, mm, one pair per Gaussian; null: "
                                                                    "computed from num_gaussians (N = 2: the "
                                                                    "paper's [20, 80] and [8, 30])", POSITIVE)
    velocity_gain: float = setting(DEFAULT_VELOCITY_GAIN, "g_v: desired tip velocity per normalized field unit, "
                                   "m/s (xdot_des = g_v F_APF, then saturated at env.bounds.v_max)", POSITIVE)
    length_scale: float = setting(DEFAULT_LENGTH_SCALE, "m per normalized field length: maps the offset "
                                  "envelope to about [-1, 1] (and scales the apf_offsets observation)", POSITIVE)
    eps_mm: float = setting(DEFAULT_EPS_MM, "the Gaussian terms' regularization length, mm: within about eps_mm of "
                            "a Gaussian's centre its pull falls linearly to 0", POSITIVE)
    decision_period: float = decision_period_setting(2.0)
    reference_period: float = setting(0.01, "seconds between two evaluations of the field at the current tip "
                                      "(paper: 100 Hz); at most action.decision_period", POSITIVE)
    eps: Optional[float] = setting(None, "eps_mm in normalized units (eps_mm / 1000 / length_scale), the field of "
                                   "configs written before eps_mm (1e-6); when set it overrides eps_mm", POSITIVE)


@register("apf")
class APFInterface(ActionInterface):
    obs_keys = ("goal_rel", "wrench", "apf_offsets")
    expected_obs_dim = 18      # goal_rel 3 + wrench 6 + 3 offsets of (1 + 2 Gaussians)
    expected_action_dim = 14   # 5 N + 4 with the default N = 2 Gaussians
    config_cls = APFConfig

    def __init__(self, physics_dt: float = 0.001, **fields):
        c = self.configure(fields)
        n = int(c.num_gaussians)
        w, s = default_gaussian_ranges(n)
        weight_ranges = w if c.gaussian_weight_ranges is None else c.gaussian_weight_ranges
        sigma_ranges = s if c.gaussian_sigma_ranges_mm is None else c.gaussian_sigma_ranges_mm
        self.decoder = APFDecoder(n, c.offset_low, c.offset_high, c.linear_weight_range,
                                  [tuple(r) for r in weight_ranges], [tuple(r) for r in sigma_ranges])
        self.N = n
        self.gain, self.length_scale = float(c.velocity_gain), float(c.length_scale)
        self.eps_mm = float(c.eps_mm) if c.eps is None else float(c.eps) * self.length_scale * 1000.0
        self.eps = float(c.eps) if c.eps is not None else self.eps_mm / 1000.0 / self.length_scale   # normalized
        self.decision_steps = period_to_steps("action.decision_period", c.decision_period, physics_dt)
        self.ref_every = period_to_steps("action.reference_period", c.reference_period, physics_dt)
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

