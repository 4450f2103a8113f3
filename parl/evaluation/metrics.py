"""Per-episode evaluation metrics of the paper's "Experiment Results" section.

Every function is pure numpy and works on ONE episode's trajectory, sampled at a fixed
rate. The rate is the 1 kHz control rate (``dt = 0.001`` s) for every method, whatever
its decision rate (PA-RL decides every 2 s, the baselines every 16 ms): the
difference-based metrics (torque variation, RMS acceleration) scale with the sampling
interval, so only trajectories sampled at one identical rate are comparable
(reading R9).

Trajectory arrays (``T`` samples):

* ``t``     (T,)   time since episode start, s
* ``pos``   (T, 3) tool-tip position, m
* ``vel``   (T, 3) tool-tip velocity, m/s
* ``force`` (T, 3) measured force (force part of the F/T wrench), N
* ``tau``   (T, J) commanded joint torques, N m (J = 7 for the Franka)

Force convention in parl: ``force`` is the noisy measured reading, as a real sensor
gives, and ``peak_force`` is taken from it; the noise-free contact force is recorded
too, as ``force_true``. Which metrics an episode gets, and their names, units and directions:
parl.evaluation.registry (``episode_metrics``, ``aggregate``).

Edge case: a one-sample episode (T == 1) has no step, so its path length, torque
variation and RMS acceleration are 0.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from parl.control.jit import njit

CONTROL_DT = 0.001  # s; the 1 kHz control rate every method is sampled at

# Sensor low-pass applied before `peak_force_filtered` (see :func:`sensor_lowpass`).
SENSOR_LOWPASS_HZ = 100.0
SENSOR_LOWPASS_ORDER = 2
# Sampling interval of `rms_acceleration_100hz` (the rate of the paper's reference loop).
COARSE_DT = 0.01


def _as_traj(x: Any, name: str, ncols: int | None = 3) -> np.ndarray:
    """Return ``x`` as a finite float (T, ncols) array (any ncols >= 1 if None)."""
    a = np.asarray(x, dtype=float)
    if a.ndim != 2 or a.shape[0] < 1 or a.shape[1] < 1 or (ncols is not None and a.shape[1] != ncols):
        want = f"(T, {ncols})" if ncols is not None else "(T, J)"
        raise ValueError(f"{name} must have shape {want} with T >= 1, got {a.shape}")
    if not np.all(np.isfinite(a)):
        # A NaN would silently poison every mean it enters.
        raise ValueError(f"{name} contains non-finite values")
    return a


def _check_dt(dt: float) -> float:
    dt = float(dt)
    if not np.isfinite(dt) or dt <= 0.0:
        raise ValueError(f"dt must be a positive finite number of seconds, got {dt}")
    return dt


def final_distance(pos: Any, goal: Any) -> float:
    """Final tool-tip-to-goal distance ``||p_T - p_g||_2`` in m.

    pos: (T, 3) tool-tip positions, m. goal: (3,) the task's true goal, m.
    """
    p = _as_traj(pos, "pos")
    g = np.asarray(goal, dtype=float)
    if g.shape != (3,) or not np.all(np.isfinite(g)):
        raise ValueError(f"goal must be a finite (3,) vector, got shape {g.shape}")
    return float(np.linalg.norm(p[-1] - g))


def path_length(pos: Any) -> float:
    """Cartesian path length ``sum_{t=2..T} ||p_t - p_{t-1}||_2`` in m (0 if T == 1).

    pos: (T, 3) tool-tip positions, m.
    """
    p = _as_traj(pos, "pos")
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


def peak_force(force: Any) -> float:
    """Peak interaction force ``max_t ||f_t||_2`` in N.

    force: (T, 3) force readings, N (parl passes the noisy measured reading).
    """
    f = _as_traj(force, "force")
    return float(np.linalg.norm(f, axis=1).max())


def sensor_lowpass(force: Any, dt: float = CONTROL_DT, cutoff_hz: float = SENSOR_LOWPASS_HZ) -> np.ndarray:
    """Causal 2nd-order Butterworth low-pass of a (T, k) signal sampled every ``dt`` s.

    The model of what a real F/T sensor reports: the 1 kHz simulated contact force carries
    1-2 ms impact spikes of the rigid-body contact that a physical sensor's elastic body and
    its internal digital filter never pass. parl's default cutoff is 100 Hz
    (``SENSOR_LOWPASS_HZ``), in the range of the selectable low-pass filters of commercial F/T
    sensors (ATI Net F/T and Bota Systems serial sensors offer cutoffs from a few Hz up to
    several hundred Hz; tens to a hundred Hz is the usual setting for force-controlled
    assembly). Bilinear transform with pre-warping, Direct Form II transposed, started at
    rest from the first sample (no start-up transient for a constant signal). No scipy.
    """
    x = np.asarray(force, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    dt = _check_dt(dt)
    fc = float(cutoff_hz)
    if not (np.isfinite(fc) and 0.0 < fc < 0.5 / dt):
        raise ValueError(f"cutoff_hz={cutoff_hz}: allowed (0, {0.5 / dt}) Hz (below Nyquist)")
    y = np.empty_like(x)
    _biquad(np.ascontiguousarray(x), *butterworth2(fc, dt), y)
    return y


def butterworth2(cutoff_hz: float, dt: float) -> tuple[float, float, float, float, float]:
    """(b0, b1, b2, a1, a2) of the 2nd-order Butterworth low-pass, bilinear with pre-warping."""
    k = np.tan(np.pi * cutoff_hz * dt)     # pre-warped analog cutoff
    q = np.sqrt(2.0)                        # 1/Q of a 2nd-order Butterworth
    norm = 1.0 / (1.0 + q * k + k * k)
    b0 = k * k * norm
    return b0, 2.0 * b0, b0, 2.0 * (k * k - 1.0) * norm, (1.0 - q * k + k * k) * norm


@njit(cache=True)
def _biquad(x, b0, b1, b2, a1, a2, y):
    """Direct Form II transposed biquad along axis 0 of x into y, each column started at rest
    from its first sample (output = input). Compiled: a Python loop over the 20k ticks of an
    episode cost ~0.1 s per evaluation episode."""
    for j in range(x.shape[1]):
        x0 = x[0, j]
        z1 = x0 * (1.0 - b0)
        z2 = x0 * (b2 - a2)
        for t in range(x.shape[0]):
            xt = x[t, j]
            yt = b0 * xt + z1
            z1 = b1 * xt - a1 * yt + z2
            z2 = b2 * xt - a2 * yt
            y[t, j] = yt


def peak_force_filtered(force: Any, dt: float = CONTROL_DT, cutoff_hz: float = SENSOR_LOWPASS_HZ) -> float:
    """Peak of ``||f_t||`` after the sensor low-pass (:func:`sensor_lowpass`, per axis), N."""
    f = _as_traj(force, "force")
    return float(np.linalg.norm(sensor_lowpass(f, dt, cutoff_hz), axis=1).max())


def torque_variation(tau: Any) -> float:
    """RMS inter-step joint-torque variation D_tau in N m (0 if T == 1).

    ``D_tau = 1/(T-1) sum_{t=2..T} sqrt( (1/J) sum_j (tau_{t,j} - tau_{t-1,j})^2 )``:
    the RMS over joints is taken per step, then averaged over steps (paper eq.).

    tau: (T, J) commanded joint torques, N m; J = tau.shape[1].
    """
    per_step = torque_steps(tau)
    return float(per_step.mean()) if per_step.size else 0.0


def torque_steps(tau: Any) -> np.ndarray:
    """(T-1,) the RMS over joints of each tick's torque change, N m: entry j is the change into
    tick j + 1 (D_tau is their mean)."""
    q = _as_traj(tau, "tau", ncols=None)
    return np.sqrt(np.mean(np.diff(q, axis=0) ** 2, axis=1))


def torque_variation_at_decisions(tau: Any, decision_steps: int) -> dict[str, float]:
    """D_tau split at the policy's decision boundaries: the torque changes into the first tick of
    each decision after the first (ticks k * decision_steps, counted from the episode's tick 0,
    where a decision's gains and targets switch) against those into every other tick.

    tau_var_boundary        N m, mean change into a boundary tick (NaN: no boundary in the episode)
    tau_var_between         N m, mean change into the ticks between boundaries
    tau_var_boundary_share  the boundary ticks' part of the summed changes (D_tau's numerator)
    """
    steps = torque_steps(tau)
    at = (np.arange(steps.size) + 1) % int(decision_steps) == 0
    total = float(steps.sum())
    return {"tau_var_boundary": float(steps[at].mean()) if at.any() else float("nan"),
            "tau_var_between": float(steps[~at].mean()) if (~at).any() else float("nan"),
            "tau_var_boundary_share": float(steps[at].sum()) / total if total > 0 else float("nan")}


def rms_acceleration(vel: Any, dt: float = CONTROL_DT) -> float:
    """RMS Cartesian acceleration A_RMS in m/s^2 (0 if T == 1).

    ``A_RMS = sqrt( 1/(T-1) sum_{t=2..T} ||(v_t - v_{t-1}) / dt||_2^2 )``.

    vel: (T, 3) tool-tip velocities, m/s. dt: sampling interval, s (fixed, same for
    every method).
    """
    v = _as_traj(vel, "vel")
    dt = _check_dt(dt)
    if v.shape[0] == 1:
        return 0.0
    acc = np.diff(v, axis=0) / dt
    return float(np.sqrt(np.mean(np.sum(acc**2, axis=1))))


def rms_acceleration_coarse(vel: Any, dt: float = CONTROL_DT, sample_dt: float = COARSE_DT) -> float:
    """A_RMS (as :func:`rms_acceleration`) of the velocity sampled every ``sample_dt`` s.

    The 1 kHz A_RMS is the paper's metric and stays the headline; this one is reported next
    to it because in contact the rigid-body simulation's 1 kHz velocity carries a 60-125 Hz
    micro-bounce that dominates the 1 kHz figure (parl docs/design.md, "Metrics"). ``vel`` is
    recorded every ``dt``; every round(sample_dt / dt)-th sample is kept (from the first).
    """
    v = _as_traj(vel, "vel")
    dt = _check_dt(dt)
    sample_dt = _check_dt(sample_dt)
    every = int(round(sample_dt / dt))
    if every < 1 or abs(every * dt - sample_dt) > 1e-9 * max(1.0, sample_dt):
        raise ValueError(f"sample_dt={sample_dt} s must be a whole multiple of dt={dt} s")
    return rms_acceleration(v[::every], every * dt)


def _coarse_or_nan(vel: Any, dt: float) -> float:
    """rms_acceleration_coarse at COARSE_DT, NaN where dt does not divide it."""
    every = int(round(COARSE_DT / dt))
    if every < 1 or abs(every * dt - COARSE_DT) > 1e-9:
        return float("nan")
    return rms_acceleration_coarse(vel, dt, COARSE_DT)


def completion_time(t: Any, success_time: float | None) -> float:
    """Time from episode start (``t[0]``) to success, in s; NaN if unsuccessful.

    t: (T,) sample times, s. success_time: time at which success was declared, s, or
    None for an unsuccessful episode (-> NaN, so failed episodes cannot be averaged in
    by accident).
    """
    tt = np.asarray(t, dtype=float)
    if tt.ndim != 1 or tt.shape[0] < 1 or not np.all(np.isfinite(tt)):
        raise ValueError(f"t must be a finite (T,) array with T >= 1, got shape {tt.shape}")
    if success_time is None:
        return float("nan")
    st = float(success_time)
    if not np.isfinite(st) or st < tt[0]:
        raise ValueError(f"success_time must be finite and >= t[0]={tt[0]}, got {st}")
    return st - float(tt[0])


def _get(traj: Any, key: str, required: bool = True) -> Any:
    if isinstance(traj, Mapping):
        if key in traj:
            return traj[key]
    elif hasattr(traj, key):
        return getattr(traj, key)
    if required:
        raise ValueError(f"traj is missing {key!r}")
    return None


# The best-checkpoint rule lives in one place (parl.evaluation.selection); re-exported here.
from parl.evaluation.selection import select_best_checkpoint  # noqa: E402,F401
