"""An episode cut into its task's phases, with the paper's motion metrics per phase, so a difference
in an episode's figures can be traced to landing speed, to contact handling or to episode length.

The task says where its phases lie (parl.tasks.base.Task.phase_bounds: a PhaseBounds of named
[start, stop) tick slices, in order, and the ticks of named events; None for a task without
phases). This module measures them, from the 1 kHz trajectory (time since start ``t``, tip
position ``pos``, tip velocity ``vel``, measured and noise-free F/T force ``force`` /
``force_true``, commanded torques ``tau``, the magnitude of the net contact force on the tool
``contact_force``):

* per phase: ``<phase>_<metric>`` for each of PHASE_METRICS (an empty phase: duration 0, the
  others NaN, so a mean over episodes skips it only where the caller asks, nanmean);
* per event: ``<event>_time`` (s, NaN if it never happens);
* the first contact, an event every contact task shares: ``touch``, the first tick whose
  contact force (MuJoCo's, on the tool) exceeds ``TOUCH_FORCE_N`` (:func:`touch_index`). Not the
  F/T reading: the sensor carries the tool, so accelerating it reads as force (a 0.2 kg tool
  accelerated at 15 m/s^2 reads 3 N with nothing touching), and an unbounded reference's first
  tick would count as a touch. Where the task's bounds name it:
  ``touch_speed`` (the tip speed just before it), ``first_contact_peak_force`` (noisy measured
  force, the paper's reading of peak force, in the ``FIRST_CONTACT_WINDOW_S`` after it), and the
  touch velocity's vertical and horizontal parts (``touch_vertical_speed``,
  ``touch_horizontal_speed``: on a horizontal surface its normal and sliding speeds, which set
  the landing's peak -- parl.replay.validation's sliding landing).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from parl.evaluation.metrics import CONTROL_DT, path_length, peak_force, rms_acceleration, torque_variation

TOUCH_FORCE_N = 1.0            # N, contact force on the tool that counts as touching the world
FIRST_CONTACT_WINDOW_S = 0.05  # s after the touch in which the landing's peak force is taken
PHASE_METRICS = ("duration", "path_length", "peak_force", "torque_variation", "rms_acceleration")
# The landing's columns where the events include a touch, in this order (module docstring).
TOUCH_COLUMNS = ("touch_speed", "first_contact_peak_force", "touch_vertical_speed", "touch_horizontal_speed")
CHANNELS = ("t", "pos", "vel", "force", "force_true", "tau")


@dataclass(frozen=True)
class PhaseBounds:
    """Where a task's phases lie in one episode (Task.phase_bounds)."""

    events: dict[str, int | None]   # event name -> its tick (None: never), in column order
    phases: dict[str, slice]        # phase name -> its [start, stop) ticks, in order


def sliding_landing_speed(vertical, horizontal, mu):
    """The speed a landing's peak force follows on a horizontal surface when friction adds
    effective mass, v_n + mu v_t (sliding away from the robot; in other directions the arm's
    friction coupling lowers it, parl.replay.validation's sliding landings). Scalars or arrays."""
    return vertical + mu * horizontal


def first_index(mask: np.ndarray) -> int | None:
    idx = np.flatnonzero(mask)
    return int(idx[0]) if idx.size else None


def trajectory_arrays(traj: dict[str, Any]) -> dict[str, np.ndarray]:
    """The channels the phase metrics read, as float arrays."""
    return {k: np.asarray(traj[k], dtype=float) for k in CHANNELS}


def touch_index(traj: dict, touch_force: float = TOUCH_FORCE_N) -> int | None:
    """The first tick whose contact force on the tool (``contact_force``, N) exceeds touch_force,
    None if none does. A trajectory without that channel (recorded before it existed) is refused:
    its F/T channel cannot tell a touch from an acceleration (module docstring)."""
    if "contact_force" not in traj:
        raise KeyError("trajectory has no 'contact_force' channel (recorded before parl kept it): re-evaluate "
                       "the policy to get one; the F/T reading cannot tell a touch from an acceleration")
    return first_index(np.asarray(traj["contact_force"], dtype=float) > touch_force)


def _metrics_of(traj: dict, sl: slice, dt: float) -> dict[str, float]:
    n = sl.stop - sl.start
    if n <= 0:
        return {"duration": 0.0, **{k: float("nan") for k in PHASE_METRICS[1:]}}
    pos, vel = traj["pos"][sl], traj["vel"][sl]
    return {"duration": n * dt, "path_length": path_length(pos), "peak_force": peak_force(traj["force"][sl]),
            "torque_variation": torque_variation(traj["tau"][sl]), "rms_acceleration": rms_acceleration(vel, dt)}


def phase_metrics(traj: dict[str, Any], bounds: PhaseBounds, dt: float = CONTROL_DT,
                  window_s: float = FIRST_CONTACT_WINDOW_S) -> dict[str, float]:
    """One flat row (module docstring): ``<phase>_<metric>`` for each phase and metric, then
    ``<event>_time`` for each event, then, where the events include ``touch``, TOUCH_COLUMNS
    (m/s, N, m/s, m/s), NaN if there was no touch."""
    traj = trajectory_arrays(traj)
    row: dict[str, float] = {}
    for phase, sl in bounds.phases.items():
        for k, v in _metrics_of(traj, sl, dt).items():
            row[f"{phase}_{k}"] = v
    for event, tick in bounds.events.items():
        row[f"{event}_time"] = float("nan") if tick is None else tick * dt
    if "touch" in bounds.events:
        touch = bounds.events["touch"]
        if touch is None:
            for k in TOUCH_COLUMNS:
                row[k] = float("nan")
        else:
            # the velocity of the tick before the force rises: the touch tick's own velocity is
            # already cut by the contact impulse
            v = traj["vel"][max(touch - 1, 0)]
            stop = min(len(traj["t"]), touch + max(1, int(round(window_s / dt))))
            row.update(touch_speed=float(np.linalg.norm(v)), first_contact_peak_force=peak_force(traj["force"][touch:stop]),
                       touch_vertical_speed=float(abs(v[2])), touch_horizontal_speed=float(np.linalg.norm(v[:2])))
    return row


def success_by_time_limit(success: np.ndarray, completion_time: np.ndarray, limits_s) -> dict[float, float]:
    """Success rate had the episode's time limit been each of ``limits_s`` (s): an episode counts
    if it succeeded no later than the limit. Exact for limits up to the one the episodes ran
    with, since an episode ends at its success and nothing before the limit depends on it
    (the observation carries no time)."""
    success = np.asarray(success, dtype=bool)
    ct = np.asarray(completion_time, dtype=float)
    return {float(T): float(np.mean(success & (np.nan_to_num(ct, nan=np.inf) <= T))) for T in limits_s}
