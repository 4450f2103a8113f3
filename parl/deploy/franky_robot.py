"""FrankyRobot: the robot contract (parl.deploy.robot) over a Franka arm through franky.

    robot = FrankyRobot("172.16.0.2", tool=(0, 0, 0.135), nominal_gains=runtime.nominal_gains)
    robot.start()                                   # takes control: impedance tracking at the current pose
    log = run_robot_episode(robot, runtime, max_ticks)
    robot.close()

Control law. franky's client-side Cartesian impedance (`franky.CartesianImpedanceTracker` over a
`CartesianImpedanceTrackingMotion`, computed in franky's C++ 1 kHz loop and sent as joint torques
through libfranka's torque interface): tau = J^T (K e + D (xdot_d - xdot)) + nullspace, the target
pose and twist read from the latest reference every cycle, gains set per axis
(`CartesianImpedanceGains.diagonal`, stiffness and damping both pinned: parl's D = 2 zeta
sqrt(K m_eff), not franky's unit-mass critical damping); franky smooths a gain change with
`gains_time_constant` (franky's default, 0.1 s; VICES sets gains per decision, switched at once in
training). `law="parl"` instead runs parl's own kernel (parl.sim.impedance.impedance_kernel, the
training law: a gain change applies at the next tick) in a Python thread at every robot state and
sends the torques through a `SimpleTorqueMotion` (50 ms watchdog). The default and why:
docs/design.md, "Robot side: what a policy file may say, and which impedance law runs on a
Franka" (franky's law tracked 4x closer on franky-sim).

Target integration (contract "tick"). franky holds the reference it was given, so `command`
moves it itself: it publishes the straight line from the previous equilibrium to the commanded
x_d in `substeps` steps over the command period (default 5: every 2 ms; the training target
moved every 1 ms), with the twist (x_d - x_prev) / period, waiting on the robot's own clock
(state.time) for each step. Orientation: the EE orientation at `start()`, held.

Frames. Task frame = franky's base frame O (z up for a floor-mounted arm). tip_pos = O_T_EE * tool
(tool: the tool tip, e.g. the peg's, in franky's EE frame, m; the EE frame is F_T_EE: flange + NE_T_EE as set in
Desk / set_ee). tip_vel = v_EE + w_EE x (R_EE tool), from franky's estimated EE twist
(state.O_dP_EE_est). The commanded EE position is x_d - R_EE0 tool (orientation held).

Wrench. `wrench_source`: a callable returning the tared (6,) wrench in the sensor frame of the
contract (a wrist F/T sensor: the paper's cell, or parl.deploy.franky_cell's simulated one), or
None for a stock Franka's external-wrench estimate K_F_ext_hat_K (from joint torques and the
model: a different sensor from the paper's F/T -- biased by model and friction errors, no
reading near singularities -- rotated here into the tool frame (z along the tool), where
"pressing down reads +f_z" holds because libfranka reports the force the robot applies to the
environment as positive). `sensor_axes`: where the wrench's axes are (parl.deploy.sensor_frame):
"ee", franky's EE frame at the orientation held (the default for K_F_ext_hat_K, and the FR3 cell's
sensor), a (3, 3) rotation (columns: the sensor's axes in the task frame, as measured on the cell),
or None (a wrench_source mounted as the policy's training sensor: the default with one).

Stops. `command` raises RobotFault (one line) when franky is no longer in control (a reflex, an
error: the robot's own reason from state.last_motion_errors / current_errors), when the state
stream stalls past `state_timeout`, or when the connection is lost; `hold()` (called by
run_robot_episode on any stop) ends the tracking motion with franky's TorqueStopMotion (ramps to
a damping-only law and brings the arm to rest).

Realtime. `realtime="ignore"` (franky.RealtimeConfig.Ignore) for a non-RT kernel (simulation,
CI); a real cell runs "enforce" on a PREEMPT_RT kernel (docs/deploy.md).
"""
from __future__ import annotations

import math
import threading
import time

import numpy as np

from parl.deploy.robot import COMMAND_PERIOD, RobotState
from parl.deploy.sensor_frame import sensor_axes as check_sensor_axes


# franky: franky's CartesianImpedanceTracker (C++ 1 kHz loop). parl: parl.sim.impedance's kernel (the
# training law) in a Python thread at every robot state, sent by a franky SimpleTorqueMotion.
LAWS = ("franky", "parl")


class RobotFault(RuntimeError):
    """The robot or its connection stopped the motion (message: one line, the robot's reason)."""


def _errors_text(errors) -> str:
    """The set flags of a franky.Errors as one line ('' if none)."""
    names = [n for n in dir(errors) if not n.startswith("_") and isinstance(getattr(errors, n, None), bool)]
    on = [n for n in names if getattr(errors, n)]
    return ", ".join(on)


class FrankyRobot:
    """A Franka behind the RobotInterface, through franky (module docstring)."""

    integration = "tick"

    def __init__(self, host: str, tool=(0.0, 0.0, 0.0), nominal_gains=None, wrench_source=None,
                 rot_stiffness: float = 30.0, rot_damping: float = 2.0, period: float = COMMAND_PERIOD,
                 substeps: int = 5, state_timeout: float = 0.05, realtime: str = "ignore",
                 load=None, law: str = "franky", null_gains=(10.0, 2.0), robot=None, sensor_axes="default",
                 gains_time_constant: float = 0.1):
        import franky

        self._f = franky
        if law not in LAWS:
            raise ValueError(f"law={law!r}: allowed: {', '.join(LAWS)}")
        self.law = law
        self.null_gains = tuple(float(g) for g in null_gains)
        if realtime not in ("ignore", "enforce"):
            raise ValueError(f"realtime={realtime!r}: allowed: ignore (non-RT kernel), enforce (PREEMPT_RT)")
        self.tool = np.asarray(tool, dtype=np.float64)
        if self.tool.shape != (3,) or not np.all(np.isfinite(self.tool)):
            raise ValueError(f"tool={tool!r}: allowed: 3 finite numbers (m, the tool tip in the EE frame)")
        for name, v in (("period", period), ("state_timeout", state_timeout), ("rot_stiffness", rot_stiffness),
                        ("rot_damping", rot_damping), ("gains_time_constant", gains_time_constant)):
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name}={v!r}: allowed: a finite number > 0")
        if not (isinstance(substeps, int) and 1 <= substeps <= 20):
            raise ValueError(f"substeps={substeps!r}: allowed: an integer in [1, 20]")
        self.period, self.substeps, self.state_timeout = float(period), substeps, float(state_timeout)
        self.rot = (float(rot_stiffness), float(rot_damping))
        self.gains_time_constant = float(gains_time_constant)
        self.nominal = None if nominal_gains is None else tuple(np.asarray(g, float).copy() for g in nominal_gains)
        self.wrench_source = wrench_source
        if isinstance(sensor_axes, str) and sensor_axes == "default":
            sensor_axes = "ee" if wrench_source is None else None
        if not (sensor_axes is None or (isinstance(sensor_axes, str) and sensor_axes == "ee")):
            sensor_axes = check_sensor_axes(sensor_axes, "sensor_axes")
        self._sensor_axes = sensor_axes
        cfg = franky.RealtimeConfig.Ignore if realtime == "ignore" else franky.RealtimeConfig.Enforce
        self.robot = robot if robot is not None else franky.Robot(host, realtime_config=cfg)
        if load is not None:
            mass, com, inertia = load
            self.robot.set_load(float(mass), [float(c) for c in com], [float(i) for i in np.ravel(inertia)])
        self.tracker = None
        self._x_e = None          # the equilibrium (tip) now published
        self._R0 = None           # EE orientation held
        self._gains = None
        self.stats = {"state_age_ms": [], "command_wait_ms": []}

    # -- frames -------------------------------------------------------------------------------
    def _pose(self, state):
        T = state.O_T_EE
        return np.asarray(T.translation, dtype=np.float64), np.asarray(T.matrix, dtype=np.float64)[:3, :3]

    def read_state(self) -> RobotState:
        s = self.robot.state
        p, R = self._pose(s)
        r = R @ self.tool
        tw = s.O_dP_EE_est
        v, w = (np.zeros(3), np.zeros(3)) if tw is None else (np.asarray(tw.linear, float), np.asarray(tw.angular, float))
        if self.wrench_source is not None:
            wrench = np.asarray(self.wrench_source(), dtype=np.float64)
        else:
            # K_F_ext_hat_K: robot-on-environment wrench in the stiffness frame K (= EE frame unless
            # EE_T_K is set); the tool frame here is the EE frame, z along the tool.
            wrench = np.asarray(s.K_F_ext_hat_K, dtype=np.float64)
        return RobotState(time=float(s.time.to_sec()), tip_pos=p + r, tip_vel=v + np.cross(w, r), wrench=wrench,
                          q=np.asarray(s.q, dtype=np.float64), dq=np.asarray(s.dq, dtype=np.float64))

    @property
    def sensor_axes(self):
        """(3, 3) the wrench's axes in the task frame, or None (module docstring, "Wrench")."""
        if isinstance(self._sensor_axes, str):       # "ee": the orientation held, else the current one
            return (self._R0 if self._R0 is not None else self._pose(self.robot.state)[1]).copy()
        return None if self._sensor_axes is None else self._sensor_axes.copy()

    @property
    def command_period(self) -> float:
        """s, this adapter's control period (`period`): the one PolicyRuntime must run at."""
        return self.period

    @property
    def equilibrium(self):
        """(3,) m, the tip equilibrium published now (None before `start`): where the runtime
        starts its reference, so its first command moves the equilibrium by at most v_max * period
        from where the arm is held, not from where the tip sags to."""
        return None if self._x_e is None else np.array(self._x_e, dtype=np.float64)

    def frames(self) -> dict:
        """What the dry run reports: EE pose, tip, the tool transform, F_T_EE / EE_T_K, mode, errors."""
        s = self.robot.state
        p, R = self._pose(s)
        return {"ee_pos": p.tolist(), "ee_R": R.tolist(), "tip_pos": (p + R @ self.tool).tolist(),
                "tool": self.tool.tolist(), "F_T_EE": np.asarray(s.F_T_EE.matrix).tolist(),
                "EE_T_K": np.asarray(s.EE_T_K.matrix).tolist(), "robot_mode": str(s.robot_mode),
                "errors": _errors_text(s.current_errors), "time_s": float(s.time.to_sec()),
                "peg_axis_down": float(-R[2, 2])}

    # -- control ------------------------------------------------------------------------------
    def _franky_gains(self, K, D):
        rk, rd = self.rot
        return self._f.CartesianImpedanceGains.diagonal(np.r_[K, [rk] * 3], np.r_[D, [rd] * 3])

    def start(self) -> None:
        """Take control: impedance tracking at the current pose, nominal gains."""
        if self.nominal is None:
            raise ValueError("nominal_gains: give (K, D) the policy was trained with (PolicyRuntime.nominal_gains)")
        if self.robot.has_errors:
            self.robot.recover_from_errors()
        s = self.robot.state
        p, R = self._pose(s)
        self._R0 = R.copy()
        self._x_e = p + R @ self.tool
        self._gains = tuple(g.copy() for g in self.nominal)
        if self.law == "parl":
            self._start_torque_law(s)
            return
        self.tracker = self._f.CartesianImpedanceTracker(self.robot, gains=self._franky_gains(*self._gains),
                                                         gains_time_constant=self.gains_time_constant)
        self._publish(self._x_e, np.zeros(3))

    # -- parl's law in a torque motion --------------------------------------------------------
    def _start_torque_law(self, s) -> None:
        self._segment = (float(s.time.to_sec()), self._x_e.copy(), self._x_e.copy())
        self._q_null = np.asarray(s.q, dtype=np.float64).copy()
        self._lock = threading.Lock()
        self._law_ticks = 0
        self._law_error = None
        self._tau, self._twist, self._zeros7 = np.zeros(7), np.zeros(6), np.zeros(7)
        self._tau_max = np.array([87.0] * 4 + [12.0] * 3)
        self._law_torque(s)          # compiles the kernel for these argument types before control starts
        self.tracker = self._f.SimpleTorqueMotion(signal_timeout=0.05, compensate_coriolis=True)
        self.robot.move(self.tracker, asynchronous=True)
        self._running = True
        self._law_thread = threading.Thread(target=self._torque_loop, name="parl-impedance", daemon=True)
        self._law_thread.start()

    def _law_torque(self, s) -> np.ndarray:
        """parl's impedance kernel (parl.sim.impedance) at robot state s, toward the current
        segment's equilibrium; gravity and Coriolis are the robot's (compensate_coriolis)."""
        from parl.sim.impedance import impedance_kernel

        t = float(s.time.to_sec())
        p_ee, R = self._pose(s)
        R = np.ascontiguousarray(R)
        r = R @ self.tool
        J = np.asarray(self.robot.model.zero_jacobian(self._f.Frame.EndEffector, s), dtype=np.float64)
        skew = np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
        jacp = np.ascontiguousarray(J[:3] - skew @ J[3:])
        with self._lock:
            t0, x0, x1 = self._segment
            K, D = self._gains
        a = min(max((t - t0) / self.period, 0.0), 1.0)
        x_e = x0 + (x1 - x0) * a
        xdot_e = (x1 - x0) / self.period if a < 1.0 else np.zeros(3)
        kn, dn = self.null_gains
        impedance_kernel(jacp, np.ascontiguousarray(J[3:]), np.array(s.q, dtype=np.float64),
                         np.array(s.dq, dtype=np.float64), p_ee + r, R, x_e, xdot_e, self._R0,
                         np.asarray(K, np.float64), np.asarray(D, np.float64), self.rot[0], self.rot[1], kn, dn,
                         self._q_null, self._zeros7, self._tau_max, self._tau, self._twist)
        return self._tau

    def _torque_loop(self) -> None:
        last = None
        try:
            while self._running:
                s = self.robot.state
                t = float(s.time.to_sec())
                if t == last:
                    time.sleep(1e-4)
                    continue
                last = t
                self.tracker.set_torque(self._law_torque(s))
                self._law_ticks += 1
        except Exception as e:   # noqa: BLE001 - surfaced by the next command
            self._law_error = f"{type(e).__name__}: {e}"

    def _publish(self, tip, tip_vel) -> None:
        f = self._f
        ee = tip - self._R0 @ self.tool
        pose = f.Affine(ee, _quat_xyzw(self._R0))
        self.tracker.set_target(pose, f.Twist(np.asarray(tip_vel, float), np.zeros(3)))

    def _check_control(self) -> None:
        if getattr(self, "_law_error", None):
            raise RobotFault(f"parl impedance loop failed: {self._law_error}")
        if not self.robot.is_in_control:
            s = self.robot.state
            why = _errors_text(s.last_motion_errors) or _errors_text(s.current_errors) or "no error reported"
            try:
                self.robot.join_motion(timeout=0.1)     # surfaces libfranka's exception, e.g. a reflex
            except Exception as e:   # noqa: BLE001 - its text is the robot's reason
                why = " ".join(str(e).split()).split(" control_command_success_rate")[0]
            raise RobotFault(f"franky is no longer in control (robot mode {s.robot_mode}): {why}")

    def _wait_until(self, t_robot: float) -> None:
        """Block until the robot's clock reaches t_robot; RobotFault if states stop coming."""
        last_t, last_wall = None, time.perf_counter()
        while True:
            self._check_control()
            t = float(self.robot.state.time.to_sec())
            now = time.perf_counter()
            if t != last_t:
                last_t, last_wall = t, now
            elif now - last_wall > self.state_timeout:
                self._check_control()     # a fault that froze the stream is reported as itself
                raise RobotFault(f"no new robot state for {(now - last_wall) * 1e3:.0f} ms "
                                 f"(state_timeout {self.state_timeout * 1e3:.0f} ms): the state stream is late or the robot is gone")
            if t >= t_robot - 1e-6:
                return
            time.sleep(2e-4)

    def command(self, x_d, xdot_d, stiffness=None, damping=None) -> None:
        if self.tracker is None:
            raise RuntimeError("FrankyRobot.command: call start() first")
        x_d = np.array(x_d, dtype=np.float64)
        for name, v in (("x_d", x_d), ("xdot_d", np.asarray(xdot_d, float))):
            if v.shape != (3,) or not np.all(np.isfinite(v)):
                raise ValueError(f"FrankyRobot.command: {name}={np.asarray(v).tolist()}; allowed: 3 finite values")
        if (stiffness is None) != (damping is None):
            raise ValueError("FrankyRobot.command: give both stiffness and damping, or neither")
        gains = self.nominal if stiffness is None else (np.asarray(stiffness, float), np.asarray(damping, float))
        self._check_control()
        if not all(np.array_equal(a, b) for a, b in zip(gains, self._gains)):
            gains = tuple(g.copy() for g in gains)
            if self.law == "parl":      # the torque loop reads them at its next tick, unsmoothed as in training
                with self._lock:
                    self._gains = gains
            else:
                self.tracker.set_gains(gains=self._franky_gains(*gains))
                self._gains = gains
        t0 = float(self.robot.state.time.to_sec())
        start = self._x_e.copy()
        ramp = (x_d - start) / self.period
        w0 = time.perf_counter()
        if self.law == "parl":
            with self._lock:
                self._segment = (t0, start, x_d.copy())
            self._wait_until(t0 + self.period)
            self._x_e = x_d
            self.stats["command_wait_ms"].append((time.perf_counter() - w0) * 1e3)
            return
        for k in range(1, self.substeps + 1):
            self._publish(start + (x_d - start) * (k / self.substeps), ramp)
            self._wait_until(t0 + self.period * k / self.substeps)
        self._x_e = x_d
        self.stats["command_wait_ms"].append((time.perf_counter() - w0) * 1e3)

    def hold(self, timeout: float = 3.0) -> None:
        """Stop commanding: end the motion with franky's TorqueStopMotion (it ramps the torque into
        a damping-only law and brings the arm to rest), waiting at most `timeout` s; if it has not
        finished by then, franky's stop() preempts the control loop. A no-op when franky already
        lost control. Raises RobotFault (one line) if the arm could not be stopped in time."""
        tr, self.tracker = self.tracker, None
        if tr is None:
            return
        if self.law == "parl":
            self._running = False
            self._law_thread.join(timeout=1.0)
        f = self._f
        try:
            if self.robot.is_in_control:
                self.robot.move(f.TorqueStopMotion(), asynchronous=True)
            finished = self.robot.join_motion(timeout=timeout)
        except Exception:   # noqa: BLE001 - franky re-raises the fault that ended the motion (reflex, watchdog)
            return
        if not finished:
            try:
                self.robot.stop()
                self.robot.join_motion(timeout=timeout)
            except Exception:   # noqa: BLE001 - the preemption surfaces as a ControlException
                pass
            if self.robot.is_in_control:
                raise RobotFault(f"the arm did not stop within {2 * timeout:.0f} s (TorqueStopMotion, then stop())")

    def move_to(self, tip, speed: float = 0.02) -> None:
        """Move the equilibrium in a straight line to `tip` at `speed` (m/s), then settle 0.3 s:
        the approach before an episode (no policy, the nominal gains)."""
        tip = np.asarray(tip, dtype=np.float64)
        n = max(1, int(math.ceil(np.linalg.norm(tip - self._x_e) / (speed * self.period))))
        for _ in range(n):
            self.command(self._x_e + (tip - self._x_e) / max(1, n - _), np.zeros(3))
        for _ in range(int(0.3 / self.period)):
            self.command(tip, np.zeros(3))

    def close(self) -> None:
        self.hold()


def _quat_xyzw(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (x, y, z, w) of a rotation matrix (franky.Affine's order)."""
    m = R
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = [0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s]
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = [(m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = [(m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s, (m[1, 0] - m[0, 1]) / s]
    q = np.asarray(q)
    return q / np.linalg.norm(q)
