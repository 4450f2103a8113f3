"""The robot contract of the deployment runtime: what a robot must offer to run an exported policy.

A robot is anything implementing `RobotInterface`:

    state = robot.read_state()                     # RobotState, at 100 Hz
    x_d, xdot_d, K, D = runtime.tick(state)        # parl.deploy.runtime.PolicyRuntime
    robot.command(x_d, xdot_d, K, D)               # returns when the next state is due

Frames and units (SI throughout)
  task frame   a fixed Cartesian frame with z up (against gravity), in which the goal estimate
               `goal_hat`, the workspace origin and every position below are expressed. In
               simulation it is MuJoCo's world frame (`SimRobot`); on a real cell it is whatever
               frame the goal estimate comes in (e.g. the Franka base frame), rotated so z is up.
  tip_pos      (3,) m, the tool tip (the controlled point; peg-in-hole: the peg tip) in the task frame.
  tip_vel      (3,) m/s, its linear velocity in the task frame.
  wrench       (6,) (f_x, f_y, f_z, tau_x, tau_y, tau_z) in N and N m, from the wrist F/T sensor,
               tared for the tool's weight at the current orientation (a free hold reads ~0), in
               the sensor frame: z along the tool from flange to tip, so pressing down reads +f_z.
               Its x and y axes are the sensor's mounting: an adapter whose sensor is not mounted
               as the policy's training sensor states `sensor_axes` (below), and the runtime
               re-expresses the wrench in the training axes before the policy reads it.
  time         s, monotonic, of the sample.
  q, dq        optional (7,) rad and rad/s, the arm's joint positions and velocities (FrankyRobot
               and SimRobot report them; None where an adapter has none): checked for
               plausibility only (parl.deploy.safety.implausible), never observed by a policy.

Rates
  `read_state` and `command` alternate at 100 Hz (period 10 ms, `COMMAND_PERIOD`). An adapter
  with another control period says so as `command_period` (s); the runtime runs at that period,
  never at one a policy file states (PolicyRuntime refuses a policy.json whose
  timing.command_period_s differs, run_robot_episode a robot whose period differs). The robot's
  own 1 kHz Cartesian impedance controller tracks its equilibrium x_e between commands:
  F = K (x_e - p) + D (xdot_e - v) on the translation, orientation held fixed (the tool pointing
  down; peg-in-hole: on the insertion axis), null space regulated. `command` blocks until the
  next period (a real adapter waits for the robot's tick; `SimRobot` advances 10 physics steps
  of 1 ms).

Commands
  x_d (3,) m and xdot_d (3,) m/s: the equilibrium at the end of the period and its velocity,
  task frame. How x_e follows is policy.json reference.integration (`PolicyRuntime.integration`,
  the rule the policy was trained with, reading R11):
    "tick"    at every 1 kHz tick x_e advances by dt (x_d - x_e0) / period from its value x_e0 at
              the command, reaching x_d at the end of the period; xdot_e = (x_d - x_e0) / period,
              which equals xdot_d while no bound is active. x_e is continuous: its per-tick step
              is at most v_max * 1 ms wherever v_max applies and the lead bound was inactive.
              The segment between two commanded points stays in the (convex) workspace box.
    "update"  x_e = x_d and xdot_e = xdot_d, held for the period (the target jumps per command).
  stiffness, damping (3,) N/m and N s/m, translational, diagonal in the task frame; None means
  the nominal gains the policy was trained with (policy.json "controller"). Only variable-
  impedance interfaces (VICES) send gains.

Safety bounds (held by every command `PolicyRuntime.tick` returns; `SafetyLimits` checks them)
  The deployment's own bounds (parl.deploy.safety: the robot owner's cell file, never the
  policy's), tightened by the policy's where policy.json reference.applies names them and by
  its workspace box: x_d inside the workspace box (task frame), ||xdot_d|| <= v_max, the
  equilibrium's displacement per command ||x_d(k) - x_d(k-1)|| <= v_max * command_period (the
  robot's period: what moves the arm; x_d(-1) is the robot's equilibrium when the episode
  starts, the adapter's optional `equilibrium` property, else the tip) and
  ||x_d - tip_pos|| <= l_max (tip_pos: the state read this tick; plus the tip's distance outside
  the workspace box, where the box projection after the lead clamp wins), and commanded gains
  within k_max / d_max. For PA-RL with the defaults (v_max
  0.03 m/s, l_max 10 mm, K 1000 N/m) the spring force of the commanded equilibrium stays below
  K l_max = 10 N; TCP-Vel has v_max and X; TCP-Pose and VICES only X (their +-2 mm per decision
  is the action box), so their spring force is bounded by the torque limits. As in training,
  xdot_d is the target's actual motion over the period saturated at v_max
  (BoundedReference.xdot_d = sat_vmax(xdot_eff)), not the desired velocity: it is 0 while a
  workspace face holds x_d and follows the tip while the lead ball drags x_d. The tip can still
  overshoot a face by its tracking dynamics; the test bound is D v_max / K + 1 mm (4.3 mm with
  the defaults) and the worst-case test (tests/test_deploy.py) sees about 2.3 mm. An adapter must
  still keep the robot's own protections (joint, velocity and torque limits, contact reflexes)
  and should stop the robot if a command arrives late or violates these bounds
  (`SafetyLimits.violations`).

A real-robot adapter is one class implementing `read_state` and `command` with these frames and
units, and optionally `hold()` (run_robot_episode calls it on any stop) and `sensor_axes`: the
(3, 3) rotation whose columns are its F/T sensor's x, y, z axes in the task frame while the tool
holds its start orientation (absent or None: mounted as the policy's training sensor;
parl.deploy.sensor_frame). parl ships
`parl.deploy.franky_robot.FrankyRobot` (a Franka through franky / libfranka, tested against
franky-sim: parl.deploy.franky_cell; docs/deploy.md) and `parl.deploy.sim_robot.SimRobot` (the
contract over parl's own simulation).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional, Protocol, runtime_checkable

import numpy as np

COMMAND_PERIOD = 0.01   # s: read_state/command rate of the contract (100 Hz)


@dataclass(frozen=True)
class RobotState:
    """One state sample (see the module docstring for frames and units)."""

    time: float            # s
    tip_pos: np.ndarray    # (3,) m, task frame
    tip_vel: np.ndarray    # (3,) m/s, task frame
    wrench: np.ndarray     # (6,) N, N m; tared, sensor frame
    q: Optional[np.ndarray] = None     # (7,) rad, joint positions, where the adapter reports them
    dq: Optional[np.ndarray] = None    # (7,) rad/s, joint velocities, likewise

    def validated(self) -> "RobotState":
        """A copy with float64 arrays of the right shapes; ValueError on wrong shapes or non-finite values."""
        out = {}
        for name, n in (("tip_pos", 3), ("tip_vel", 3), ("wrench", 6), ("q", 7), ("dq", 7)):
            if name in ("q", "dq") and getattr(self, name) is None:
                continue
            a = np.array(getattr(self, name), dtype=np.float64)
            if a.shape != (n,):
                raise ValueError(f"RobotState.{name}: shape {a.shape}; allowed: ({n},)")
            if not np.all(np.isfinite(a)):
                raise ValueError(f"RobotState.{name}: non-finite value {a.tolist()}")
            out[name] = a
        t = float(self.time)
        if not math.isfinite(t):
            raise ValueError(f"RobotState.time: {self.time!r}; allowed: finite seconds")
        return RobotState(time=t, **out)


@runtime_checkable
class RobotInterface(Protocol):
    """What the runtime drives: state in, bounded equilibrium out, at 100 Hz."""

    def read_state(self) -> RobotState:
        """The latest state sample (task frame, SI units)."""
        ...

    def command(self, x_d: np.ndarray, xdot_d: np.ndarray, stiffness: Optional[np.ndarray] = None,
                damping: Optional[np.ndarray] = None) -> None:
        """Set the impedance equilibrium (and optionally the translational gains) for the next
        period; returns when the next state is due."""
        ...


class SafetyStop(RuntimeError):
    """The runtime stopped the episode: an implausible state, a command that would break a bound,
    a late state or a robot fault. The message is one line; `log` holds the episode's
    trajectory up to the stop (run_robot_episode)."""

    def __init__(self, reason: str, log: dict | None = None):
        super().__init__(reason)
        self.reason = reason
        self.log = log


@dataclass(frozen=True)
class SafetyLimits:
    """The bounds every command obeys: the deployment's (parl.deploy.safety), tightened by the
    policy's trained ones, the workspace placed in the task frame."""

    v_max: float           # m/s
    l_max: float           # m
    ws_low: np.ndarray     # (3,) m, task frame
    ws_high: np.ndarray    # (3,) m, task frame
    k_max: np.ndarray = field(default_factory=lambda: np.full(3, np.inf))   # (3,) N/m
    d_max: np.ndarray = field(default_factory=lambda: np.full(3, np.inf))   # (3,) N s/m

    def violations(self, x_d, xdot_d, tip_pos, stiffness=None, damping=None, tol: float = 1e-9,
                   x_prev=None, period: float | None = None) -> list[str]:
        """Human-readable list of the bounds a command breaks (empty: the command is safe). With
        x_prev (the previous commanded x_d) and period (the robot's control period, s) also the
        equilibrium's displacement over the period against v_max: what moves the arm, whatever
        xdot_d says."""
        x_d, xdot_d, p = (np.asarray(v, dtype=np.float64) for v in (x_d, xdot_d, tip_pos))
        out = []
        if not (np.all(np.isfinite(x_d)) and np.all(np.isfinite(xdot_d))):
            return [f"non-finite command x_d={x_d.tolist()} xdot_d={xdot_d.tolist()}"]
        v = float(np.linalg.norm(xdot_d))
        if v > self.v_max + tol:
            out.append(f"||xdot_d|| = {v:.6g} m/s > v_max = {self.v_max} m/s")
        if x_prev is not None:
            step = float(np.linalg.norm(x_d - np.asarray(x_prev, dtype=np.float64)))
            if step > (self.v_max + tol) * period:
                out.append(f"||x_d - x_d_prev|| = {step:.6g} m in one {period * 1e3:g} ms period > v_max * period "
                           f"= {self.v_max * period:.6g} m ({step / period:.6g} m/s > v_max = {self.v_max} m/s)")
        lead = float(np.linalg.norm(x_d - p))
        # The reference projects x_d into the workspace after the lead clamp. Projection onto the
        # box is non-expansive, so with the tip outside the box by d_out (tracking overshoot of a
        # face) the projected x_d is within l_max + d_out of the tip: that much lead is the
        # workspace bound winning, not a lead violation.
        d_out = float(np.linalg.norm(p - np.clip(p, self.ws_low, self.ws_high)))
        if lead > self.l_max + d_out + tol:
            out.append(f"||x_d - p|| = {lead:.6g} m > l_max = {self.l_max} m"
                       + (f" + {d_out:.3g} m (tip outside the workspace)" if d_out > 0 else ""))
        if np.any(x_d < self.ws_low - tol) or np.any(x_d > self.ws_high + tol):
            out.append(f"x_d = {x_d.tolist()} outside the workspace [{self.ws_low.tolist()}, {self.ws_high.tolist()}]")
        for name, g, cap in (("stiffness", stiffness, self.k_max), ("damping", damping, self.d_max)):
            if g is None:
                continue
            g = np.asarray(g, dtype=np.float64)
            if g.shape != (3,) or not np.all(np.isfinite(g)) or np.any(g <= 0) or np.any(g > cap * (1 + tol)):
                out.append(f"{name} {g.tolist()} outside (0, {cap.tolist()}]")
        return out

    def contains(self, p, tol: float = 0.0) -> bool:
        p = np.asarray(p, dtype=np.float64)
        return bool(np.all(p >= self.ws_low - tol) and np.all(p <= self.ws_high + tol))
