"""gymnasium face of the peg-in-hole task, for users of other RL libraries.

    import gymnasium, parl
    env = gymnasium.make("parl/PegInHole-v0", action="apf")   # or tcp_vel, tcp_pose, vices

It wraps the TorchRL env from `parl.envs.factory.make_env` (batch size []), so physics, interfaces,
normalization and observations are the same as for TorchRL training:
  action space       Box([-1, 1]^A, float32): the interface's normalized action
  observation space  Box(-inf, inf, (D,), float32): the flat `observation` vector
Numpy <-> torch conversion happens once per decision (one action in, one observation out).
`info` carries success, distance (m), sim_error, goal_err_xy (m), physics_steps and
is_success (= success, the name Stable-Baselines3 looks for).

Seeding: `reset(seed=s)` seeds the task's generator with s (so the episode equals the one of
`make_env(..., seed=s)`); later `reset()` calls continue that stream. The very first reset without
a seed draws the task seed from `self.np_random`.
`reset(options={"hole_offset": (x, y), "estimate_error": (ex, ey)})` (metres) fixes the next
episode's hole offset and goal-estimate error instead of sampling them.

Only numpy and gymnasium are imported here at module level, so `import parl` (which calls
`register_envs()`) stays cheap; torch, TorchRL and MuJoCo load when an env is constructed.
"""
from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

ENV_ID = "parl/PegInHole-v0"
ENTRY_POINT = "parl.envs.gym:PegInHoleGymEnv"


def register_envs() -> None:
    """Register `parl/PegInHole-v0` with gymnasium (idempotent; entry point by string, no heavy imports)."""
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point=ENTRY_POINT)


def _config(cls, value, name: str):
    """Accept None, an instance of the config dataclass, or a dict of its fields."""
    if value is None or isinstance(value, cls):
        return value
    if isinstance(value, dict):   # keys and types: OmegaConf's structured config of cls, as for conf/
        from parl.config import build_dataclass
        return build_dataclass(name, cls, {k: v.tolist() if isinstance(v, np.ndarray) else v for k, v in value.items()})
    raise ValueError(f"{name}: {type(value).__name__}; allowed: None, a dict or {cls.__name__}")


class PegInHoleGymEnv(gymnasium.Env):
    """gymnasium.Env over `make_env(action, action_kwargs, task, gains, bounds, obs_scale)`.

    task / gains / bounds / obs_scale may be the config dataclasses (TaskConfig, ImpedanceGains,
    ReferenceBounds, ObsScale) or plain dicts of their fields (convenient with gymnasium.make).
    """

    metadata = {"render_modes": []}

    def __init__(self, action: str = "apf", action_kwargs: dict | None = None, task=None, gains=None,
                 bounds=None, obs_scale=None, render_mode: str | None = None):
        import torch
        from torchrl.envs.utils import step_mdp

        from parl.envs.factory import make_env
        from parl.envs.peg_in_hole import ObsScale, ReferenceBounds
        from parl.sim.impedance import ImpedanceGains
        from parl.sim.task import TaskConfig

        if render_mode is not None:
            raise ValueError(f"render_mode={render_mode!r}: rendering is not supported; allowed: None")
        self.render_mode = None
        self._torch = torch
        self._step_mdp = step_mdp
        self.env = make_env(action, action_kwargs, _config(TaskConfig, task, "task"),
                            _config(ImpedanceGains, gains, "gains"), _config(ReferenceBounds, bounds, "bounds"),
                            _config(ObsScale, obs_scale, "obs_scale"), seed=None)
        self.action_name = action
        a_dim = int(self.env.action_spec.shape[-1])
        o_dim = int(self.env.observation_spec["observation"].shape[-1])
        self.action_space = spaces.Box(-1.0, 1.0, shape=(a_dim,), dtype=np.float32)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(o_dim,), dtype=np.float32)
        self._td = None            # the TorchRL state between steps (step counter, init flag, ...)
        self._task_seeded = False

    @property
    def base_env(self):
        """The TorchRL PegInHoleEnv (sim, interface, reference, episode_trajectory())."""
        return self.env.base_env

    # -- gymnasium API -------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        if seed is not None:
            self.env.set_seed(int(seed))
            self._task_seeded = True
        elif not self._task_seeded:
            self.env.set_seed(int(self.np_random.integers(0, 2**62)))
            self._task_seeded = True
        opts = dict(options or {})
        chosen = {}
        for key in ("hole_offset", "estimate_error"):
            if key in opts:
                v = np.asarray(opts.pop(key), dtype=float)
                if v.shape != (2,) or not np.all(np.isfinite(v)):
                    raise ValueError(f"options[{key!r}]={v.tolist()}: allowed: 2 finite values (x, y) in metres")
                chosen[key] = v
        if opts:
            raise ValueError(f"options: unknown keys {sorted(opts)}; allowed: ['estimate_error', 'hole_offset']")
        self._td = self.env.reset(**chosen)
        return self._td.get("observation").numpy().copy(), self._info(self._td)

    def step(self, action):
        if self._td is None:
            raise RuntimeError("step() called before reset()")
        a = np.asarray(action, dtype=np.float32)
        if a.shape != self.action_space.shape:
            raise ValueError(f"action: shape {a.shape}; allowed: {self.action_space.shape}")
        td = self._td.set("action", self._torch.from_numpy(a.copy()))
        td = self.env.step(td)
        nxt = td.get("next")
        obs = nxt.get("observation").numpy().copy()
        reward = float(nxt.get("reward").item())
        terminated = bool(nxt.get("terminated").item())
        truncated = bool(nxt.get("truncated").item())
        info = self._info(nxt)
        self._td = self._step_mdp(td)
        return obs, reward, terminated, truncated, info

    def close(self):
        self._td = None
        self.env.close(raise_if_closed=False)
        super().close()

    @staticmethod
    def _info(td) -> dict:
        success = bool(td.get("success").item())
        return {
            "success": success,
            "is_success": success,
            "distance": float(td.get("distance").item()),
            "sim_error": bool(td.get("sim_error").item()),
            "goal_err_xy": td.get("goal_err_xy").numpy().astype(np.float64),
            "physics_steps": int(td.get("physics_steps").item()),
        }
