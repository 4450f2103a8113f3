"""InterfaceTransform: the TorchRL half of every action interface (see parl.interfaces.base).

Kept apart from the numpy `ActionInterface` so that the deployment runtime (parl.deploy) can
import the interfaces' reference laws without TorchRL.
"""
from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.data import Bounded, Composite, Unbounded
from torchrl.envs.transforms import Transform

from parl.interfaces.base import ActionInterface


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
        self._low_np, self._high_np = self._low.numpy(), self._high.numpy()   # views of the buffers

    # policy -> env
    def physical_action(self, a: np.ndarray) -> np.ndarray:
        """Normalized float32 action (clipped to [-1, 1]) -> physical float32 action: the map of
        `_inv_apply_transform`, on numpy (what the evaluation calls per decision)."""
        if not np.isfinite(a).all():
            raise ValueError(f"action: non-finite values {a.tolist()} from the policy; "
                             "allowed: finite values in [-1, 1] (nothing was sent to the simulator)")
        lo, hi = self._low_np, self._high_np
        t = np.float32(0.5) * (np.minimum(np.maximum(a, np.float32(-1.0)), np.float32(1.0)) + np.float32(1.0))
        # Convex combination (as APFDecoder.decode): -1 -> low and +1 -> high exactly in float32
        # (low + t * (high - low) misses high by an ulp); the clamp removes rounding overshoot.
        x = lo * (np.float32(1.0) - t) + hi * t
        return np.minimum(np.maximum(x, lo), hi)

    def _inv_apply_transform(self, action: torch.Tensor) -> torch.Tensor:
        # In float32 numpy: on a few-element action the eight torch ops of this map cost ~60 us per
        # decision, numpy's ~10 us; the same IEEE float32 operations, so the result is bit-identical
        # (tests/test_interfaces.py checks it against the torch formula).
        out = torch.from_numpy(self.physical_action(action.detach().cpu().numpy().astype(np.float32, copy=False)))
        return out if action.device == out.device else out.to(action.device)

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
