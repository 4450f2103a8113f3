"""The simulated Panda with its impedance controller and F/T sensor, in a world a task fills:
the 1 kHz loop, the episode's record, timeout and simulation faults. Task-agnostic: the scene,
the episode draw, the per-tick success / termination kernel, the reward and the goal are the
task's (parl.tasks.base.Task). Knows nothing about RL libraries or action interfaces: it advances
the physics under a reference generator it queries at the reference rate.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import mujoco
import numpy as np

from parl.sim import native_loop
from parl.sim.ft_sensor import FTSensor
from parl.sim.impedance import CartesianImpedance, ImpedanceGains
from parl.sim.model import NJ, Scene

# A reference generator, called every `ref_every` physics steps: (p_c, v_c) -> (x_d, xdot_d), the
# impedance target held until the next call; or, when `advance` is given an integrator (target
# integration at the control rate), (p_c, v_c) -> the desired velocity (3,) m/s it integrates.
ReferenceFn = Callable[[np.ndarray, np.ndarray], "tuple[np.ndarray, np.ndarray] | np.ndarray"]


class Trajectory:
    """Per-tick record of one episode at the physics rate, preallocated for the timeout."""

    def __init__(self, capacity: int):
        self.capacity = capacity
        self.t = np.zeros(capacity)
        self.pos = np.zeros((capacity, 3))
        self.vel = np.zeros((capacity, 3))
        self.wrench = np.zeros((capacity, 6))     # tared, noise-free, sensor frame
        self.tau = np.zeros((capacity, NJ))
        self.x_d = np.zeros((capacity, 3))
        self.contact = np.zeros(capacity)       # |net contact force on the tool|, N (MuJoCo's solver)
        self.n = 0

    def as_dict(self, rng: np.random.Generator | None = None, sensor: FTSensor | None = None) -> dict:
        """Copies of the filled part; with rng and sensor, also the noisy measured wrench."""
        n = self.n
        out = {"t": self.t[:n].copy(), "pos": self.pos[:n].copy(), "vel": self.vel[:n].copy(),
               "wrench_true": self.wrench[:n].copy(), "tau": self.tau[:n].copy(), "x_d": self.x_d[:n].copy(),
               "contact_force": self.contact[:n].copy()}
        noisy = out["wrench_true"] + (sensor.noise(rng, n) if (rng is not None and sensor is not None) else 0.0)
        out["wrench"] = noisy
        out["force"] = noisy[:, :3]
        out["force_true"] = out["wrench_true"][:, :3]
        return out


@dataclass
class AdvanceResult:
    steps: int = 0
    success: bool = False
    timeout: bool = False
    task_end: bool = False      # the task's kernel ended the episode without success
    sim_error: str = ""


class ImpedanceSim:
    """The simulated world of one environment instance: the robot plus `task` (a
    parl.tasks.base.Task, whose goal / goal_hat arrays this sim shares)."""

    def __init__(self, task, gains: ImpedanceGains | None = None, scene: Scene | None = None):
        self.task = task
        self.cfg = task.cfg
        self.scene = scene or Scene(task.scene_xml(), task.tip_site, task.tool_body)
        for k, v in task.bind(self.scene).items():
            setattr(self.scene.ids, k, v)
        m, d = self.scene.model, self.scene.data
        self.m, self.d = m, d
        ids = self.scene.ids
        self.dt = self.scene.dt
        self.start_tip = np.asarray(task.start_tip(self.scene), dtype=float)
        self.q_start = self.scene.solve_start_posture(self.start_tip)
        d.qpos[:NJ] = self.q_start
        mujoco.mj_forward(m, d)
        self.R_start = d.site_xmat[ids.tip].reshape(3, 3).copy()
        # the F/T sensor's axes in the world at the start orientation (policy.json observation.sensor_axes)
        self.sensor_axes = d.site_xmat[ids.ft_site].reshape(3, 3).copy()
        self.controller = CartesianImpedance(m, d, ids.tip, gains or ImpedanceGains(),
                                             self.scene.torque_limits, self.q_start)
        self.controller.set_orientation(self.R_start)
        force_std, torque_std = task.sensor_noise()
        self.sensor = FTSensor(d, ids.ft_site, ids.ft_force_adr, ids.ft_torque_adr, self.scene.payload_mass,
                               self.scene.payload_com, m.opt.gravity, force_std, torque_std)
        low, high = task.workspace(self.scene)
        self.ws_low, self.ws_high = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
        self.max_ticks = int(round(task.timeout / self.dt))
        self.sat_ticks_limit = max(1, int(round(task.saturation_limit / self.dt)))
        self.traj = Trajectory(self.max_ticks + 1)
        self.rng = np.random.default_rng(0)
        self.goal = task.goal
        self.goal_hat = task.goal_hat
        self.tick = 0
        self.sat_ticks = 0
        self.success = False
        self.success_time = None
        self._p = np.zeros(3)
        self._v = np.zeros(3)
        self._loop_args = None      # built on first use (parl.sim.native_loop)
        self._v_cmd = np.zeros(3)   # latest desired velocity of an integrated reference (held between updates)
        self._ref_args = (None, None)   # (integrator, its native-loop arguments)
        self._no_ref = (False, np.zeros(3), self._v_cmd, 0.0, 0.0, np.zeros(3), np.ones(3), 1.0, np.zeros(3),
                        np.zeros(3), np.zeros(3))

    # -- episode -----------------------------------------------------------------------------
    def seed(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)

    def reset(self, **episode) -> None:
        """New episode: the task draws it from this sim's generator (keywords fix parts of it,
        Task.reset) and places its world before the state is recomputed."""
        m, d = self.m, self.d
        task = self.task
        episode = task.check_episode(episode)
        mujoco.mj_resetData(m, d)
        d.qpos[:NJ] = self.q_start
        task.kernel_state[:] = 0
        task.reset(self.rng, self.scene, **episode)
        mujoco.mj_forward(m, d)
        p = d.site_xpos[self.scene.ids.tip]
        self.controller.reset_gains()
        self.controller.set_target(p, np.zeros(3))
        self.tick = 0
        self.sat_ticks = 0
        self.success = False
        self.success_time = None
        self.traj.n = 0
        self._p[:] = p
        self._v[:] = 0.0
        self._v_cmd[:] = 0.0

    # -- state ---------------------------------------------------------------------------------
    @property
    def tip_pos(self) -> np.ndarray:
        return self._p

    @property
    def tip_vel(self) -> np.ndarray:
        return self._v

    def distance(self) -> float:
        return float(np.linalg.norm(self._p - self.goal))

    def reward(self) -> float:
        return self.task.reward(self._p, self.success)

    def observe_wrench(self) -> np.ndarray:
        """Tared F/T reading with per-observation noise (N, N m; sensor frame)."""
        w = self.sensor.read().copy()
        if not self.task.frozen_noise:
            w += self.sensor.noise(self.rng)
        return w

    def episode_trajectory(self, rng: np.random.Generator | None = None) -> dict:
        """The episode so far at the physics rate; noisy wrench drawn from rng (default: own)."""
        return self.traj.as_dict(rng if rng is not None else self.rng, self.sensor)

    # -- the 1 kHz loop ------------------------------------------------------------------------
    def _native_loop_args(self) -> tuple[tuple, tuple, np.ndarray]:
        """The compiled loop's arguments before and after (n, step1_done, state): arrays are views
        of MjData / the controller's buffers (fixed for the sim's lifetime, updated in place), so
        they are gathered once -- each MjData attribute access builds a new array object."""
        m, d, ctrl, traj, sensor, task = self.m, self.d, self.controller, self.traj, self.sensor, self.task
        g = ctrl.gains
        site = self.scene.ids.tip
        tip = d.site_xpos[site]
        pre = (m._address, d._address, ctrl._jacp.ctypes.data, ctrl._jacr.ctypes.data, site)
        post = (self.max_ticks, self.sat_ticks_limit, self.dt, ctrl._jacp, ctrl._jacr, d.qpos,
                d.qvel, tip, d.site_xmat[site].reshape(3, 3), ctrl.x_d, ctrl.xdot_d, ctrl.R_d, ctrl.K,
                ctrl.D, np.array([g.rot_stiffness, g.rot_damping, g.null_stiffness, g.null_damping]), ctrl.q_null,
                d.qfrc_bias, ctrl.tau_max, ctrl.tau, ctrl.twist, d.ctrl, d.sensordata, sensor.fa, sensor.ta,
                self.scene.ids.tool_contact_adr, d.site_xmat[self.scene.ids.ft_site].reshape(3, 3),
                sensor.hold_world, sensor.com, d.qacc,
                traj.t, traj.pos, traj.vel, traj.wrench, traj.tau, traj.x_d, traj.contact, task.kernel,
                task.kernel_params, task.kernel_state)
        return pre, post, tip

    def _integrator_args(self, integrator) -> tuple:
        if integrator is None:
            return self._no_ref
        if self._ref_args[0] is not integrator:
            r = integrator
            self._ref_args = (r, (True, r.x_d, self._v_cmd, r.v_max, r.l_max, r.ws_low, r.ws_high, r.dt, r._x_new,
                                  r.xdot_d, r.xdot_eff))
        return self._ref_args[1]

    def advance(self, n_steps: int, reference: ReferenceFn, ref_every: int, integrator=None) -> AdvanceResult:
        """Run up to n_steps physics steps; query `reference` every `ref_every` steps (counted
        from the episode start), recompute the impedance torque every step, record every tick,
        and stop early on the task's success or end (its kernel), timeout or a simulation fault.
        The ticks between two reference queries run as one compiled call (parl.sim.native_loop).

        integrator: None -- `reference` returns the target (x_d, xdot_d), held until the next
        query (one jump per update). A parl.control.reference.BoundedReference (already reset,
        its dt the physics step) -- `reference` returns the desired velocity, held until the next
        query, and the integrator advances by one step at every tick with this tick's tip; the
        impedance target follows it (integration at the control rate, reading R11)."""
        m, d, ctrl, traj = self.m, self.d, self.controller, self.traj
        if self._loop_args is None:
            self._loop_args = self._native_loop_args()
        pre, post, p = self._loop_args          # p: the tool-tip site position (a view of MjData)
        ref_args = self._integrator_args(integrator)
        st = np.array([self.tick, self.sat_ticks, traj.n], dtype=np.int64)
        res = AdvanceResult()
        code = native_loop.RAN
        while res.steps < n_steps:
            if st[native_loop.TICK] >= self.max_ticks:
                code = native_loop.TIMEOUT
                break
            phase = int(st[native_loop.TICK]) % ref_every
            first = phase == 0
            if first:
                mujoco.mj_step1(m, d)
                # a reference callback may read the sim's state: bring it up to date
                self.tick, self.sat_ticks, traj.n = (int(v) for v in st)
                self._p[:] = p
                if integrator is None:
                    x_d, xdot_d = reference(self._p, self._v)
                    ctrl.set_target(x_d, xdot_d)
                else:
                    v = np.asarray(reference(self._p, self._v), dtype=np.float64)
                    if v.shape != (3,) or not np.all(np.isfinite(v)):
                        raise ValueError(f"xdot_desired: {v.tolist()}; allowed: 3 finite values (m/s)")
                    self._v_cmd[:] = v
            ran, code = native_loop.run_ticks(*pre, min(ref_every - phase, n_steps - res.steps), first, st, *post,
                                              *ref_args)
            res.steps += ran
            if code != native_loop.RAN:
                break
        self.tick, self.sat_ticks, traj.n = (int(v) for v in st)
        ctrl.saturated = self.sat_ticks > 0
        if code == native_loop.TIMEOUT:
            res.timeout = True
        elif code == native_loop.NONFINITE:
            res.sim_error = "non-finite acceleration"
        elif code == native_loop.SATURATED:
            res.sim_error = "torque limit hit continuously"
        elif code == native_loop.TASK_END:
            res.task_end = True
        elif code == native_loop.SUCCESS:
            self.success = True
            self.success_time = self.tick * self.dt
            res.success = True
        n = traj.n
        if n:
            self._p[:] = traj.pos[n - 1]
            self._v[:] = traj.vel[n - 1]
        if not res.sim_error and d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number > 0:
            res.sim_error = "MuJoCo reported an unstable simulation (bad qacc)"
        if self.tick >= self.max_ticks and not res.success:
            res.timeout = True
        return res
