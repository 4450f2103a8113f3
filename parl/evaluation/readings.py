"""The paper's peak force and RMS acceleration under each reading its text leaves open.

The paper (PA-RL, Sec. Experiments, "Motion quality") reports the peak measured interaction
force and the RMS Cartesian acceleration without saying how the force was filtered or at what
rate the velocity was sampled, nor whether the episode's first moments count. These columns
give each figure under the plausible readings, per episode, from the same 1 kHz trajectory as
the headline metrics (parl.evaluation.registry), so a page can say which reading comes closest
to the paper's values and whether the ranking of the methods depends on it:

  peak force    raw (the headline `peak_force`), after the 100 Hz sensor low-pass
                (`peak_force_filtered`), after a 10 Hz low-pass (`peak_force_10hz`: a heavily
                filtered F/T stream); the same 2nd-order Butterworth (metrics.sensor_lowpass),
                run over the whole episode
  A_RMS         from the velocity at 1 kHz (the headline `rms_acceleration`), sampled every
                10 ms (`rms_acceleration_100hz`) and sampled at the policy's decisions
                (`rms_acceleration_decision`: every decision_steps ticks from the start, the
                rate at which the policy itself sees the motion)
  _after_1s     each of the six without the episode's first second (ticks t >= 1 s; the filter
                still runs from the start, so no filter transient enters)

Only the columns the registry does not already compute are returned (readings()).
"""
from __future__ import annotations

from typing import Any

import numpy as np

from parl.evaluation.metrics import (CONTROL_DT, COARSE_DT, SENSOR_LOWPASS_HZ, _as_traj, _check_dt, rms_acceleration,
                                     sensor_lowpass)

HEAVY_LOWPASS_HZ = 10.0   # the 10 Hz reading of the force
SKIP_S = 1.0              # the "without the first second" readings

READING_COLUMNS = ("peak_force_10hz", "rms_acceleration_decision", "peak_force_after_1s",
                   "peak_force_filtered_after_1s", "peak_force_10hz_after_1s", "rms_acceleration_after_1s",
                   "rms_acceleration_100hz_after_1s", "rms_acceleration_decision_after_1s")


def _peak(f: np.ndarray) -> float:
    return float(np.linalg.norm(f, axis=1).max()) if len(f) else float("nan")


def _rms_sampled(v: np.ndarray, first: int, every: int, dt: float) -> float:
    """A_RMS of the velocity at ticks first, first + every, ...; NaN with fewer than 2 samples."""
    s = v[first::every]
    return rms_acceleration(s, every * dt) if len(s) >= 2 else float("nan")


def readings(traj: dict[str, Any], decision_steps: int, dt: float = CONTROL_DT) -> dict[str, float]:
    """READING_COLUMNS of one episode (module doc); `traj` has `force` and `vel`, (T, 3) at dt."""
    f = _as_traj(traj["force"], "force")
    v = _as_traj(traj["vel"], "vel")
    dt = _check_dt(dt)
    d = int(decision_steps)
    if d < 1:
        raise ValueError(f"decision_steps={decision_steps}: allowed: an integer >= 1")
    lp100 = sensor_lowpass(f, dt, SENSOR_LOWPASS_HZ)
    lp10 = sensor_lowpass(f, dt, HEAVY_LOWPASS_HZ)
    k = int(round(SKIP_S / dt))               # the first tick at or after 1 s
    coarse = int(round(COARSE_DT / dt))
    first_decision = -(-k // d) * d           # the first decision boundary at or after 1 s
    return {"peak_force_10hz": _peak(lp10),
            "rms_acceleration_decision": _rms_sampled(v, 0, d, dt),
            "peak_force_after_1s": _peak(f[k:]),
            "peak_force_filtered_after_1s": _peak(lp100[k:]),
            "peak_force_10hz_after_1s": _peak(lp10[k:]),
            "rms_acceleration_after_1s": _rms_sampled(v, k, 1, dt),
            "rms_acceleration_100hz_after_1s": _rms_sampled(v, k, coarse, dt),
            "rms_acceleration_decision_after_1s": _rms_sampled(v, first_decision, d, dt)}
