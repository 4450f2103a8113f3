"""What every action interface provides, and the Transform they all share.

An interface has two halves:
* a numpy `ActionInterface` (the reference law): physical action bounds, decision period, and
  `desired_velocity(p_c, v_c)` queried at the reference rate. It is shared with deployment, so it
  knows nothing about torch.
* `InterfaceTransform`, a TorchRL Transform that maps the policy's action in [-1, 1] affinely
  onto the physical bounds (inverse direction) and derives the interface's own observations from
  the base env's `last_action` (forward direction). Stateless, so it works on batched envs.
"""
from __future__ import annotations

import abc
from typing import Callable

import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.data import Bounded, Composite, Unbounded
from torchrl.envs.transforms import Transform

INTERFACES: dict[str, Callable[..., "ActionInterface"]] = {}


def register(name: str):
    def deco(cls):
        INTERFACES[name] = cls
        cls.name = name
        return cls
    return deco


def get_interface(name: str, **kwargs) -> "ActionInterface":
    if name not in INTERFACES:
        raise ValueError(f"action.name={name!r}: unknown interface; allowed: {sorted(INTERFACES)}")
    return INTERFACES[name](**kwargs)


class ActionInterface(abc.ABC):
    """Base numpy reference law. Subclasses set `low`, `high`, `decision_steps`, `ref_every`."""

    name = "base"
    low: np.ndarray
    high: np.ndarray
    decision_steps: int = 16     # physics steps (1 ms) per policy decision
    ref_every: int = 16          # physics steps per reference update
    obs_keys: tuple[str, ...] = ("goal_rel", "wrench")   # what the policy sees, in order

    @property
    def action_dim(self) -> int:
        return int(self.low.shape[0])

    def decode(self, a: np.ndarray) -> np.ndarray:
        """Normalized action in [-1, 1] (clipped) -> physical parameters (affine)."""
        a = np.asarray(a, dtype=float)
        if a.shape != self.low.shape:
            raise ValueError(f"action: shape {a.shape}, expected {self.low.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action: non-finite value {a.tolist()}; allowed: finite values in [-1, 1]")
        t = 0.5 * (np.clip(a, -1.0, 1.0) + 1.0)
        # Convex combination: -1 -> low and +1 -> high exactly; the clip removes rounding overshoot.
        return np.clip(self.low * (1.0 - t) + self.high * t, self.low, self.high)

    def encode(self, x: np.ndarray) -> np.ndarray:
        return 2.0 * (np.asarray(x, dtype=float) - self.low) / (self.high - self.low) - 1.0

    def initial_action(self) -> np.ndarray:
        """The physical action reported as `last_action` right after reset."""
        return 0.5 * (self.low + self.high)

    def begin_decision(self, action: np.ndarray, sim) -> None:
        """Called once per decision with the physical action (already validated)."""
        self.action = np.asarray(action, dtype=float)

    def reset(self, sim) -> None:
        self.action = self.initial_action()
        sim.controller.reset_gains()

    @abc.abstractmethod
    def desired_velocity(self, p_c: np.ndarray, v_c: np.ndarray, sim) -> np.ndarray:
        """Unsaturated reference velocity (m/s) at the current state; the bounded reference
        generator saturates, integrates and constrains it."""

    def extra_observations(self, last_action: torch.Tensor) -> dict[str, torch.Tensor]:
        """Interface-specific observations from the physical last action (torch, batched)."""
        return {}

    def extra_observation_dims(self) -> dict[str, int]:
        return {}


class InterfaceTransform(Transform):
    """Normalized action <-> physical parameters, plus the interface's observations and the flat
    policy input `observation` (its `obs_keys` concatenated in order). One transform instead of a
    chain: at 62.5 Hz every transform's per-step overhead counts against the physics."""

    def __init__(self, interface: ActionInterface):
        super().__init__(in_keys=["last_action"], out_keys=[*interface.extra_observation_dims(), "observation"],
                         in_keys_inv=["action"], out_keys_inv=["action"])
        self.interface = interface
        self.register_buffer("_low", torch.as_tensor(interface.low, dtype=torch.float32))
        self.register_buffer("_high", torch.as_tensor(interface.high, dtype=torch.float32))

    # policy -> env
    def _inv_apply_transform(self, action: torch.Tensor) -> torch.Tensor:
        if not torch.isfinite(action).all():
            raise ValueError(f"action: non-finite values {action.tolist()} from the policy; "
                             "allowed: finite values in [-1, 1] (nothing was sent to the simulator)")
        t = 0.5 * (action.clamp(-1.0, 1.0) + 1.0)
        # Convex combination (as APFDecoder.decode): -1 -> low and +1 -> high exactly in float32
        # (low + t * (high - low) misses high by an ulp); the clamp removes rounding overshoot.
        x = self._low * (1.0 - t) + self._high * t
        return torch.minimum(torch.maximum(x, self._low), self._high)

    # env -> policy
    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        extra = self.interface.extra_observations(next_tensordict.get("last_action"))
        for k, v in extra.items():
            next_tensordict.set(k, v)
        parts = [extra[k] if k in extra else next_tensordict.get(k) for k in self.interface.obs_keys]
        next_tensordict.set("observation", torch.cat(parts, dim=-1))
        return next_tensordict

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        return self._call(tensordict_reset)

    def transform_action_spec(self, action_spec):
        # Receives the full (composite) action spec; replace the "action" leaf by [-1, 1].
        leaf = action_spec["action"] if isinstance(action_spec, Composite) else action_spec
        norm = Bounded(low=-1.0, high=1.0, shape=leaf.shape, dtype=leaf.dtype, device=leaf.device)
        if isinstance(action_spec, Composite):
            action_spec["action"] = norm
            return action_spec
        return norm

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        batch = observation_spec.shape
        dims = self.interface.extra_observation_dims()
        for k, n in dims.items():
            observation_spec[k] = Unbounded(shape=(*batch, n), dtype=torch.float32, device=observation_spec.device)
        total = sum(dims[k] if k in dims else observation_spec[k].shape[-1] for k in self.interface.obs_keys)
        observation_spec["observation"] = Unbounded(shape=(*batch, total), dtype=torch.float32,
                                                    device=observation_spec.device)
        return observation_spec


def period_to_steps(name: str, period: float, dt: float) -> int:
    """A period (s) as a whole number of physics steps; clear error otherwise."""
    n = int(round(period / dt)) if np.isfinite(period) else 0
    if n < 1 or abs(n * dt - period) > 1e-9:
        raise ValueError(f"{name}={period}: must be a positive multiple of the physics timestep {dt} s")
    return n


def normalized(x: torch.Tensor, low: np.ndarray, high: np.ndarray) -> torch.Tensor:
    lo = torch.as_tensor(low, dtype=x.dtype, device=x.device)
    hi = torch.as_tensor(high, dtype=x.dtype, device=x.device)
    return 2.0 * (x - lo) / (hi - lo) - 1.0
