"""gymnasium face of the peg-in-hole task, for users of other RL libraries.

    import gymnasium, parl   # `import parl` registers the id (parl/__init__.py)
    env = gymnasium.make("parl/PegInHole-v0", action="apf")   # or tcp_vel, tcp_pose, vices

It wraps the TorchRL env from `parl.envs.factory.make_env` (batch size []), so physics, interfaces,
normalization and observations are the same as for TorchRL training:
  action space       Box([-1, 1]^A, float32): the interface's normalized action
  observation space  Box(-inf, inf, (D,), float32): the flat `observation` vector
`step` runs the numpy halves the evaluation runs (parl.rollout.grid.grid_episode_steps):
InterfaceTransform.physical_action, ImpedanceEnv.decide and ActionInterface.flat_observation, so
a decision costs what an evaluation decision costs, with no TensorDict built (the same
observation, reward and flags as TorchRL's env.step: tests/test_gym.py). `reset` goes through the
TorchRL env. The observation is the policy's input only; `info` carries the ground truth kept out
of it (success, distance (m) and goal_err_xy (m) to the true goal) and sim_error, physics_steps
and is_success (= success, the name Stable-Baselines3 looks for).

Rendering (offscreen, mujoco.Renderer, the camera of parl.sim.camera, `render_size=(height, width)`,
default 480 x 640):
  "rgb_array"       render() is the scene now: one frame per decision, so metadata["render_fps"] is
                    the decision rate (0.5 for PA-RL's 2 s decisions, 62.5 for the baselines). What
                    gymnasium's RecordVideo and SB3's VecVideoRecorder take: one frame per step.
  "rgb_array_list"  frames at `video_fps` (default 25) of simulated time, also within a decision
                    (every 1/video_fps s of the 1 kHz simulation, ImpedanceEnv.decide's `every`;
                    the episode is the one without rendering); render() returns those since the
                    last reset() or render(), and metadata["render_fps"] is that frame rate (the
                    whole ticks per frame it rounds to: 25 -> 40 ms). For a video a person can
                    watch of any interface: parl.envs.RecordVideo (gymnasium's RecordVideo, which
                    keeps only the last frame of each step's list, made to keep them all), or
                    gymnasium.utils.save_video.save_video(env.render(), folder,
                    fps=env.metadata["render_fps"]) at the episode's end.
A frame costs ~0.1-0.5 s where GL is software (llvmpipe), mostly MuJoCo's 4096 x 4096 shadow map.
GL: MuJoCo picks its GL context class when first imported, from $MUJOCO_GL; unset, that is GLFW,
which needs a display. So with $MUJOCO_GL unset the renderer does not use MuJoCo's pick: it builds
its context from the first of egl, osmesa that renders in a child process
(parl.sim.gl_backend.pick_gl_backend), whether or not MuJoCo was imported before (by an env made
without rendering, say). With $MUJOCO_GL set, MuJoCo's own context is used.

Seeding: `reset(seed=s)` seeds the task's generator with s (so the episode equals the one of
`make_env(..., seed=s)`); later `reset()` calls continue that stream. The very first reset without
a seed draws the task seed from `self.np_random`.
`reset(options={"hole_offset": (x, y), "estimate_error": (ex, ey)})` (metres) fixes the next
episode's hole offset and goal-estimate error instead of sampling them.

Only numpy and gymnasium are imported here at module level, so `import parl.envs` (which calls
`register_envs()`) stays cheap; torch, TorchRL and MuJoCo load when an env is constructed.
"""
from __future__ import annotations

import os
import sys
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from parl import GYM_ENV_ID as ENV_ID
from parl import register_gym_envs as register_envs   # noqa: F401 - `import parl` registers already
from parl.sim.gl_backend import RenderUnavailable, pick_gl_backend


def _config(cls, value, name: str):
    """Accept None, an instance of the config dataclass, or a dict of its fields."""
    if value is None or isinstance(value, cls):
        return value
    if isinstance(value, dict):   # keys and types: OmegaConf's structured config of cls, as for conf/
        from parl.config_fields import build_dataclass
        return build_dataclass(name, cls, {k: v.tolist() if isinstance(v, np.ndarray) else v for k, v in value.items()})
    raise ValueError(f"{name}: {type(value).__name__}; allowed: None, a dict or {cls.__name__}")


class PegInHoleGymEnv(gymnasium.Env):
    """gymnasium.Env over `make_env(action, action_kwargs, task, gains, bounds, obs_scale)`.

    task / gains / bounds / obs_scale may be the config dataclasses (TaskConfig, ImpedanceGains,
    ReferenceBounds, ObsScale) or plain dicts of their fields (convenient with gymnasium.make).
    """

    metadata = {"render_modes": ["rgb_array", "rgb_array_list"], "render_fps": 30}   # render_fps: per instance

    def __init__(self, action: str = "apf", action_kwargs: dict | None = None, task=None, gains=None,
                 bounds=None, obs_scale=None, render_mode: str | None = None,
                 render_size: tuple[int, int] = (480, 640), video_fps: float = 25.0):
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode={render_mode!r}: allowed: None, 'rgb_array', 'rgb_array_list'")
        h, w = (int(v) for v in render_size)
        if not (h > 0 and w > 0):
            raise ValueError(f"render_size={tuple(render_size)}: allowed: (height, width), both > 0")
        if not (np.isfinite(video_fps) and video_fps > 0):
            raise ValueError(f"video_fps={video_fps}: allowed: a frame rate > 0 (frames per simulated second)")
        from parl.envs.factory import interface_transform, make_env
        from parl.control.reference import ReferenceBounds
        from parl.sim.impedance import ImpedanceGains
        from parl.tasks.peg_in_hole import TaskConfig
        from parl.tasks.peg_in_hole import ObsScale

        self.render_mode, self.render_size = render_mode, (h, w)
        self._renderer = self._camera = None
        self._frames: list[np.ndarray] = []   # rgb_array_list: since the last reset() or render()
        self.env = make_env(action, action_kwargs, _config(TaskConfig, task, "task"),
                            _config(ImpedanceGains, gains, "gains"), _config(ReferenceBounds, bounds, "bounds"),
                            _config(ObsScale, obs_scale, "obs_scale"), seed=None)
        self._tf = interface_transform(self.env)
        self._layout = self.base_env.buffer_layout()
        dt = self.base_env.sim.dt
        period = self.base_env.interface.decision_steps * dt
        self._frame_ticks = max(1, round(1.0 / (video_fps * dt)))   # rgb_array_list: ticks per frame
        fps = 1.0 / (self._frame_ticks * dt) if render_mode == "rgb_array_list" else 1.0 / period
        self.metadata = {**self.metadata, "render_fps": fps}
        self.action_name = action
        a_dim = int(self.env.action_spec.shape[-1])
        o_dim = int(self.env.observation_spec["observation"].shape[-1])
        self.action_space = spaces.Box(-1.0, 1.0, shape=(a_dim,), dtype=np.float32)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(o_dim,), dtype=np.float32)
        self._started = False      # reset() called since construction
        self._task_seeded = False

    @property
    def base_env(self):
        """The TorchRL ImpedanceEnv (sim, interface, reference, episode_trajectory())."""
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
        td = self.env.reset(**chosen)
        self._started = True
        self._camera = None   # the hole moves between episodes
        if self.render_mode == "rgb_array_list":
            self._frames = [self._frame()]
        success = bool(td.get("success").item())
        return td.get("observation").numpy().copy(), self._info(
            success, float(td.get("distance").item()), bool(td.get("sim_error").item()),
            td.get("goal_err_xy").numpy(), int(td.get("physics_steps").item()))

    def step(self, action):
        if not self._started:
            raise RuntimeError("step() called before reset()")
        a = np.asarray(action, dtype=np.float32)
        if a.shape != self.action_space.shape:
            raise ValueError(f"action: shape {a.shape}; allowed: {self.action_space.shape}")
        base = self.base_env
        if self.render_mode == "rgb_array_list":
            d = base.decide(self._tf.physical_action(a), every=(self._frame_ticks, self._add_frame))
        else:
            d = base.decide(self._tf.physical_action(a))
        parts = {name: d.buffer[sl] for name, sl in self._layout.items()}
        obs = base.interface.flat_observation(parts)
        info = self._info(bool(base.sim.success), float(parts["distance"][0]), d.sim_error, parts["goal_err_xy"],
                          d.physics_steps)
        # the reward as the TorchRL env reports it (float32 in its TensorDict)
        return obs, float(np.float32(d.reward)), d.terminated, d.truncated, info

    def render(self):
        """rgb_array: the scene now, an (H, W, 3) uint8 array. rgb_array_list: the frames since the
        last reset() or render() (at metadata["render_fps"]). None without a render_mode."""
        if self.render_mode == "rgb_array":
            return self._frame()
        if self.render_mode == "rgb_array_list":
            frames, self._frames = self._frames, []
            return frames
        return None

    def _add_frame(self):
        self._frames.append(self._frame())

    def _frame(self) -> np.ndarray:
        sim = self.base_env.sim
        if self._renderer is None:
            self._renderer = _offscreen_renderer(sim.m, *self.render_size)
        if self._camera is None:
            from parl.sim.camera import overview_camera
            self._camera = overview_camera(sim)
        self._renderer.update_scene(sim.d, camera=self._camera)
        return self._renderer.render().copy()

    def close(self):
        self._started = False
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        self.env.close(raise_if_closed=False)
        super().close()

    @staticmethod
    def _info(success: bool, distance: float, sim_error: bool, goal_err_xy, physics_steps: int) -> dict:
        return {
            "success": success,
            "is_success": success,
            "distance": distance,
            "sim_error": sim_error,
            "goal_err_xy": np.asarray(goal_err_xy, dtype=np.float32).astype(np.float64),
            "physics_steps": int(physics_steps),
        }


_BACKEND: list[str] = []   # the GL backend found for this process (the probe costs a child process)


def _offscreen_renderer(model, height: int, width: int):
    """A mujoco.Renderer whose GL context renders offscreen, in whatever order envs were made
    (module docstring: GL). RuntimeError naming the backends tried if none renders."""
    import mujoco

    from parl.sim.camera import allow_offscreen_size
    allow_offscreen_size(model, width, height)
    try:
        if os.environ.get("MUJOCO_GL"):
            return mujoco.Renderer(model, height, width)
        if not _BACKEND:
            _BACKEND.append(pick_gl_backend(for_child=True))
        if _BACKEND[0] == "egl":
            from mujoco.egl import GLContext
        elif _BACKEND[0] == "osmesa":
            from mujoco.osmesa import GLContext
        else:
            raise RenderUnavailable(f"MUJOCO_GL={_BACKEND[0]!r}: no offscreen context class for it")
        # mujoco.Renderer builds its context from its module's gl_context.GLContext: that class,
        # for this construction only (the renderer keeps the context it made)
        gl_context = sys.modules[mujoco.Renderer.__module__].gl_context
        chosen, gl_context.GLContext = gl_context.GLContext, GLContext
        try:
            return mujoco.Renderer(model, height, width)
        finally:
            gl_context.GLContext = chosen
    except Exception as e:   # noqa: BLE001 - GL init errors come in several types
        raise RuntimeError(f"render_mode: offscreen rendering unavailable ({type(e).__name__}: {e}); "
                           "set MUJOCO_GL=egl or osmesa before importing mujoco") from None
