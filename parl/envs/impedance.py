"""ImpedanceEnv(task, interface): a TorchRL EnvBase over the numpy simulation of a task
(parl.tasks.base.Task) driven through an action interface. One env step = one policy decision.

Inside `_step` the 1 kHz physics + impedance controller run in numpy/numba, with the
interface's reference law queried at its reference rate through the bounded reference
generator (the workspace X, and v_max / l_max where the interface's `reference_bounds` name
them); the target is integrated at every 1 ms tick from the latest reference velocity, or jumps
once per update (`ReferenceBounds.integration`). Torch is touched once per decision.

Observations (float32, scaled to O(1) for a network): first the task's robot-state entries
(task.state_observations, written by task.write_state_observation; peg-in-hole's:
  goal_rel  (3)  (estimated goal - peg tip, noisy) / obs_scale.length  (default 0.05 m)
  wrench    (6)  tared F/T, noisy; force / obs_scale.force (10 N), torque / obs_scale.torque (1 N m)
  tcp_vel   (3)  peg-tip velocity / obs_scale.velocity (0.03 m/s; null: bounds.v_max)), then
  last_action (A) the physical action now applied (interfaces derive their observations from it)
Info entries (not for the policy; logging and evaluation): success, distance (m), goal_err_xy (m),
sim_error, physics_steps, episode_reward (running return of the episode). The first three are
ground truth (PRIVILEGED_KEYS: the true goal and the outcome), kept beside the policy's entries in
the spec for the training loop and evaluation: the policy's input is the one key `observation`
(added by InterfaceTransform); parl.envs.factory.observation_keys(env) says which key is which. The per-tick trajectory of the episode stays in the env
(`episode_trajectory()`), out of the replay buffer.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from parl.control.reference import INTEGRATION_MODES, BoundedReference, ReferenceBounds  # noqa: F401 - re-exported
from parl.interfaces.base import ActionInterface
from parl.interfaces.context import LawContext
from parl.sim.impedance import ImpedanceGains
from parl.sim.world import AdvanceResult, ImpedanceSim
from parl.tasks.base import ObsScale, Task


# Entries of the observation spec that are not robot state (ImpedanceEnv._make_specs)
PRIVILEGED_KEYS = ("success", "distance", "goal_err_xy")         # ground truth: the true goal, the outcome
BOOKKEEPING_KEYS = ("sim_error", "physics_steps", "episode_reward")


@dataclass(slots=True)
class Decision:
    """One decision's outcome (ImpedanceEnv.decide). buffer: the float32 observation buffer
    (ImpedanceEnv.buffer_layout names its entries); reward as the env reports it (float32 in
    the TensorDict)."""

    buffer: np.ndarray
    reward: float
    terminated: bool
    truncated: bool
    sim_error: bool
    physics_steps: int

    @property
    def done(self) -> bool:
        return self.terminated or self.truncated


class _Counters:
    __slots__ = ("episode_return", "sim_errors")

    def __init__(self):
        self.episode_return = 0.0
        self.sim_errors = 0


class ImpedanceEnv(EnvBase):
    def __init__(self, task: Task, interface: ActionInterface, gains: ImpedanceGains | None = None,
                 bounds: ReferenceBounds | None = None, obs_scale: ObsScale | None = None, seed: int | None = None,
                 device="cpu", sim: ImpedanceSim | None = None):
        super().__init__(device=device, batch_size=torch.Size([]))
        self.task = task
        self.interface = interface
        self.sim = sim if sim is not None else task.make_sim(gains)
        # What the interface's law sees of the simulation (both updated in place by the sim).
        self.law = LawContext(goal_hat=self.sim.goal_hat, gains=self.sim.controller.translational)
        self.bounds = bounds or ReferenceBounds()
        self.bounds.validate()
        self.obs_scale = obs_scale or ObsScale()
        dt = self.sim.dt
        applies = interface.reference_bounds
        self.tick_integration = self.bounds.integration == "tick"
        self.reference = BoundedReference(self.bounds.v_max if "v_max" in applies else None,
                                          self.bounds.l_max if "l_max" in applies else None,
                                          self.sim.ws_low, self.sim.ws_high,
                                          dt if self.tick_integration else interface.ref_every * dt)
        self._integrator = self.reference if self.tick_integration else None
        # Per-step scalars live in a plain object: EnvBase is an nn.Module, whose __setattr__
        # costs ~12 us per assignment, every decision.
        self.counters = _Counters()
        sizes = {**{e.key: e.dim for e in task.state_observations}, "last_action": interface.action_dim,
                 "distance": 1, "goal_err_xy": 2, "episode_reward": 1}
        stops = np.cumsum(list(sizes.values()))
        self._layout = {k: slice(int(b - n), int(b)) for (k, n), b in zip(sizes.items(), stops)}
        self._split = list(sizes.values())
        self._buffer_size = int(stops[-1])
        self._make_specs()
        self._ref_fn = self._desired_velocity if self.tick_integration else self._reference_update
        if seed is not None:
            self.set_seed(seed)

    # -- specs -------------------------------------------------------------------------------
    def _make_specs(self) -> None:
        A = self.interface.action_dim
        f32 = torch.float32
        self.observation_spec = Composite(
            **{e.key: Unbounded(shape=(e.dim,), dtype=f32) for e in self.task.state_observations},
            last_action=Bounded(low=torch.as_tensor(self.interface.low, dtype=f32),
                                high=torch.as_tensor(self.interface.high, dtype=f32), shape=(A,), dtype=f32),
            success=Categorical(2, shape=(1,), dtype=torch.bool),
            distance=Unbounded(shape=(1,), dtype=f32),
            goal_err_xy=Unbounded(shape=(2,), dtype=f32),
            sim_error=Categorical(2, shape=(1,), dtype=torch.bool),
            physics_steps=Unbounded(shape=(1,), dtype=torch.int64),
            episode_reward=Unbounded(shape=(1,), dtype=f32),
        )
        self.action_spec = Bounded(low=torch.as_tensor(self.interface.low, dtype=f32),
                                   high=torch.as_tensor(self.interface.high, dtype=f32), shape=(A,), dtype=f32)
        self.reward_spec = Unbounded(shape=(1,), dtype=f32)
        self.done_spec = Composite(
            done=Categorical(2, shape=(1,), dtype=torch.bool),
            terminated=Categorical(2, shape=(1,), dtype=torch.bool),
            truncated=Categorical(2, shape=(1,), dtype=torch.bool),
        )

    # -- core --------------------------------------------------------------------------------
    def _reference_update(self, p_c: np.ndarray, v_c: np.ndarray):
        return self.reference.step(self.interface.desired_velocity(p_c, v_c, self.law), p_c)

    def _desired_velocity(self, p_c: np.ndarray, v_c: np.ndarray):
        return self.interface.desired_velocity(p_c, v_c, self.law)

    def buffer_layout(self) -> dict[str, slice]:
        """The observation buffer's entries (float32), in order: the task's robot state
        (task.state_observations), the physical action now applied, then the info entries.
        `_observation` splits it into the TensorDict's views; the evaluation reads it directly
        (parl.rollout.grid)."""
        return dict(self._layout)

    def _observation_buffer(self, sim_error: bool) -> tuple[np.ndarray, bool]:
        """(the float32 observation buffer, sim_error): one buffer, filled in place of a dozen
        small arrays, whose building costs more than the 16 physics steps of a baseline decision.
        A non-finite entry is zeroed and makes the step a simulation error."""
        s = self.sim
        at = self._layout
        buf = np.empty(self._buffer_size, dtype=np.float32)
        self.task.write_state_observation(buf, s, self.obs_scale, self.obs_scale.velocity_scale(self.bounds.v_max))
        buf[at["last_action"]] = self.interface.action
        buf[at["distance"]] = s.distance()
        buf[at["goal_err_xy"]] = s.tip_pos[:2] - s.goal[:2]
        buf[at["episode_reward"]] = self.counters.episode_return
        if not np.isfinite(buf).all():
            # A diverged state must not reach the replay buffer: zero the bad entries and flag
            # the step as a simulation error (the episode then ends as truncated).
            np.nan_to_num(buf, copy=False, nan=0.0, posinf=0.0, neginf=0.0)
            sim_error = True
        return buf, sim_error

    def _observation(self, buf: np.ndarray, sim_error: bool, physics_steps: int) -> dict:
        flags = torch.from_numpy(np.array([self.sim.success, sim_error]))
        return {
            **dict(zip(self._layout, torch.from_numpy(buf).split(self._split))),
            "success": flags[0:1], "sim_error": flags[1:2],
            "physics_steps": torch.from_numpy(np.array([physics_steps], dtype=np.int64)),
        }

    def _reset(self, tensordict: TensorDictBase | None = None, **episode) -> TensorDictBase:
        """New episode. Keywords fix parts of the task's episode draw (the task's reset; for
        peg-in-hole hole_offset / estimate_error, m, x-y: evaluation grids, scripted and transfer
        runs), passed as `env.reset(hole_offset=...)` (EnvBase.reset and TransformedEnv hand reset
        keywords to this method; reset-TensorDict keys would not reach it: TransformedEnv keeps
        only the state-spec keys of that TensorDict)."""
        s = self.sim
        s.reset(**episode)
        self.interface.reset(self.law)
        x0 = self.reference.reset(s.tip_pos, s.tip_pos)
        s.controller.set_target(x0, np.zeros(3))
        self.counters.episode_return = 0.0
        out = self._observation(*self._observation_buffer(False), physics_steps=0)
        f = torch.zeros(1, dtype=torch.bool)
        out.update(done=f, terminated=f.clone(), truncated=f.clone())
        return TensorDict._new_unsafe(out, batch_size=torch.Size([]), device=self.device)

    def decide(self, action: np.ndarray, every: tuple[int, Callable[[], None]] | None = None) -> "Decision":
        """One decision in numpy: the physical action (validated, clipped to the interface's
        bounds) is applied for the decision period. What `_step` wraps into a TensorDict, and what
        the evaluation calls directly (a TensorDict per decision costs more than the physics of
        a 62.5 Hz decision).
        every=(k, f): also call f() at each tick of the decision that is a multiple of k (counted
        from the episode start), the sim's state then being that tick's; the episode is the same
        (video frames within a decision: parl.envs.gym)."""
        action = np.asarray(action, dtype=np.float64)
        if action.shape != (self.interface.action_dim,) or not np.all(np.isfinite(action)):
            raise ValueError(f"action: {action.tolist()} is not a finite vector of size {self.interface.action_dim}; "
                             "nothing was sent to the simulator")
        action = np.minimum(np.maximum(action, self.interface.low), self.interface.high)
        self.interface.begin_decision(action, self.law)
        if every is None:
            res = self.sim.advance(self.interface.decision_steps, self._ref_fn, self.interface.ref_every,
                                   self._integrator)
        else:
            res = self._advance_calling(self.interface.decision_steps, *every)
        sim_error = bool(res.sim_error)
        reward = self.sim.reward()
        if not np.isfinite(reward):
            reward, sim_error = 0.0, True
        self.counters.episode_return += reward
        buf, sim_error = self._observation_buffer(sim_error)
        if sim_error:
            self.counters.sim_errors += 1
        terminated = bool(res.success or res.task_end) and not sim_error
        truncated = (bool(res.timeout) or sim_error) and not terminated
        return Decision(buf, float(reward), terminated, truncated, sim_error, res.steps)

    def _advance_calling(self, n_steps: int, k: int, f: Callable[[], None]) -> AdvanceResult:
        """sim.advance(n_steps) in pieces that end on the multiples of k, with f() called there.
        advance counts its reference schedule from the episode start, so the pieces run the ticks
        one call would (tests/test_gym.py compares the episodes); it stops where one call would,
        except after MuJoCo's bad-qacc warning (a simulation fault), which advance reports only
        when it returns: then the pieces end at the next multiple of k."""
        s, ran = self.sim, 0
        if k < 1:
            raise ValueError(f"every: k={k}; allowed: an integer >= 1 (ticks)")
        while True:
            want = min(n_steps - ran, k - s.tick % k)
            res = s.advance(want, self._ref_fn, self.interface.ref_every, self._integrator)
            ran += res.steps
            if res.steps and s.tick % k == 0:
                f()
            if ran >= n_steps or res.steps < want or res.success or res.timeout or res.task_end or res.sim_error:
                res.steps = ran
                return res

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        d = self.decide(tensordict.get("action").detach().cpu().numpy())
        out = self._observation(d.buffer, d.sim_error, d.physics_steps)
        out["reward"] = torch.from_numpy(np.array([d.reward], dtype=np.float32))
        flags = torch.from_numpy(np.array([d.terminated, d.truncated, d.done]))
        out["terminated"], out["truncated"], out["done"] = flags[0:1], flags[1:2], flags[2:3]
        return TensorDict._new_unsafe(out, batch_size=torch.Size([]), device=self.device)

    def _set_seed(self, seed: int | None) -> None:
        self.sim.seed(0 if seed is None else int(seed))
        self._seed = seed

    @property
    def sim_errors(self) -> int:
        """Decisions that ended in a simulation fault since this env was built."""
        return self.counters.sim_errors

    # -- evaluator access ----------------------------------------------------------------------
    def episode_trajectory(self) -> dict:
        tr = self.sim.episode_trajectory()
        tr.update(self.task.episode_record())   # the task's own outcome channels (its metrics')
        tr["goal"] = self.sim.goal.copy()
        tr["success"] = self.sim.success
        tr["success_time"] = self.sim.success_time
        return tr
