"""The peak force and A_RMS readings (parl.evaluation.readings) against signals whose value under
each reading is known by hand."""
from __future__ import annotations

import numpy as np
import pytest

from parl.evaluation.metrics import peak_force, peak_force_filtered, rms_acceleration
from parl.evaluation.readings import READING_COLUMNS, readings

T = 5000          # 5 s at 1 kHz
t = np.arange(T) * 1e-3


def test_each_reading_of_known_signals():
    v = np.zeros((T, 3))
    v[:, 0] = 0.2 * t                         # constant 0.2 m/s^2: every sampling reads 0.2
    v[:1000, 1] = 0.05 * np.sin(2 * np.pi * 100 * t[:1000])   # a 100 Hz wobble in the first second only
    f = np.zeros((T, 3))
    f[500, 2] = 30.0                          # a 1 ms spike in the first second
    f[3000:, 2] = 5.0                         # a sustained 5 N from 3 s on
    r = readings({"force": f, "vel": v}, decision_steps=2000)
    assert list(r) == list(READING_COLUMNS)
    # the 10 Hz low-pass passes the sustained 5 N (2nd-order Butterworth: ~4 % overshoot) and not the spike
    assert 5.0 < r["peak_force_10hz"] < 5.3 and r["peak_force_10hz_after_1s"] == r["peak_force_10hz"]
    assert r["peak_force_after_1s"] == 5.0 and peak_force(f) == 30.0
    assert 5.0 < r["peak_force_filtered_after_1s"] < 5.3 < peak_force_filtered(f)
    # the wobble is in the 1 kHz A_RMS of the whole episode only
    assert rms_acceleration(v) > 5.0                     # ~31 m/s^2 amplitude over 1 s of 5
    assert r["rms_acceleration_after_1s"] == pytest.approx(0.2)
    assert r["rms_acceleration_100hz_after_1s"] == pytest.approx(0.2)
    # decisions at 0, 2, 4 s sample the ramp and not the wobble (sin = 0 at the samples)
    assert r["rms_acceleration_decision"] == pytest.approx(0.2)
    assert r["rms_acceleration_decision_after_1s"] == pytest.approx(0.2)   # the boundaries at 2 and 4 s


def test_a_decision_reading_needs_two_decisions():
    v = np.zeros((1500, 3))
    r = readings({"force": np.zeros((1500, 3)), "vel": v}, decision_steps=2000)
    assert np.isnan(r["rms_acceleration_decision"]) and np.isnan(r["rms_acceleration_decision_after_1s"])
    with pytest.raises(ValueError, match="decision_steps=0"):
        readings({"force": np.zeros((10, 3)), "vel": np.zeros((10, 3))}, decision_steps=0)
