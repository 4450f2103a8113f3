"""Metrics against hand-computed values on synthetic 1 kHz trajectories."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from parl.evaluation.registry import aggregate, episode_metrics
from parl.evaluation.metrics import (
    completion_time,
    final_distance,
    path_length,
    peak_force,
    peak_force_filtered,
    rms_acceleration,
    rms_acceleration_coarse,
    sensor_lowpass,
    select_best_checkpoint,
    torque_variation,
)

DT = 0.001


def _traj(T, pos=None, vel=None, force=None, tau=None):
    t = np.arange(T) * DT
    return {
        "t": t,
        "pos": np.zeros((T, 3)) if pos is None else pos,
        "vel": np.zeros((T, 3)) if vel is None else vel,
        "force": np.zeros((T, 3)) if force is None else force,
        "tau": np.zeros((T, 7)) if tau is None else tau,
    }


def test_straight_line_constant_speed():
    T, speed = 2001, 0.03  # 2 s at 30 mm/s
    t = np.arange(T) * DT
    u = np.array([1.0, 2.0, -2.0]) / 3.0  # unit direction
    p0 = np.array([0.1, -0.2, 0.3])
    pos = p0 + np.outer(speed * t, u)
    vel = np.tile(speed * u, (T, 1))
    duration = (T - 1) * DT
    assert path_length(pos) == pytest.approx(speed * duration, rel=1e-12)
    assert rms_acceleration(vel, DT) == 0.0
    goal = p0 + u * (speed * duration + 0.004)  # 4 mm beyond the end, on the line
    assert final_distance(pos, goal) == pytest.approx(0.004, rel=1e-9)


def test_constant_acceleration_rms_is_a():
    T, a = 1500, 0.7
    t = np.arange(T) * DT
    d = np.array([0.0, 0.6, 0.8])
    vel = np.outer(a * t, d)
    assert rms_acceleration(vel, DT) == pytest.approx(a, rel=1e-9)


def test_sinusoid_rms_acceleration():
    # x(t) = r sin(w t), v = r w cos(w t); two full periods (N = 2000 steps at 1 Hz).
    # (v_k - v_{k-1})/dt = -(2 r w / dt) sin(w dt / 2) sin(w t_{k-1/2}); sin^2 over an
    # integer number of periods averages to exactly 1/2, so
    # A_RMS = sqrt(2) r w sin(w dt / 2) / dt, which -> r w^2 / sqrt(2) as dt -> 0.
    r, w, N = 0.02, 2 * math.pi, 2000
    t = np.arange(N + 1) * DT
    vel = np.zeros((N + 1, 3))
    vel[:, 0] = r * w * np.cos(w * t)
    exact = math.sqrt(2) * r * w * math.sin(w * DT / 2) / DT
    got = rms_acceleration(vel, DT)
    assert got == pytest.approx(exact, rel=1e-9)
    # Continuous value: the sinc factor differs from 1 by (w dt / 2)^2 / 6 ~ 1.6e-6.
    assert got == pytest.approx(r * w**2 / math.sqrt(2), rel=1e-5)


def test_rms_acceleration_scales_with_dt():
    # Same velocity samples read at twice the interval -> half the acceleration.
    vel = np.cumsum(np.ones((10, 3)), axis=0)
    assert rms_acceleration(vel, 2 * DT) == pytest.approx(rms_acceleration(vel, DT) / 2)


def test_torque_step():
    T, s = 500, 0.35
    tau = np.full((T, 7), 1.5)
    tau[200:, 4] += s
    expected = (s / math.sqrt(7)) / (T - 1)
    assert torque_variation(tau) == pytest.approx(expected, rel=1e-12)


def test_torque_variation_is_mean_of_per_step_rms():
    # Steps of 1 and 3 on one of two joints: per-step RMS 1/sqrt2, 3/sqrt2 -> mean over
    # the 2 steps is 2/sqrt2 = sqrt2 (an RMS over all steps would give sqrt5).
    tau = np.array([[0.0, 0.0], [1.0, 0.0], [4.0, 0.0]])
    assert torque_variation(tau) == pytest.approx(math.sqrt(2))


def test_force_spike():
    T = 300
    rng = np.random.default_rng(0)
    force = rng.uniform(-0.1, 0.1, size=(T, 3))
    force[123] = [3.0, -4.0, 12.0]  # norm 13
    assert peak_force(force) == pytest.approx(13.0, rel=1e-12)


def test_single_sample_episode():
    tr = _traj(1, pos=np.array([[0.0, 0.0, 0.01]]), force=np.array([[0.0, 0.0, 2.0]]))
    m = episode_metrics(tr, goal=np.zeros(3), success=False)
    assert m["path_length"] == 0.0
    assert m["torque_variation"] == 0.0
    assert m["rms_acceleration"] == 0.0
    assert m["final_distance"] == pytest.approx(0.01)
    assert m["peak_force"] == pytest.approx(2.0)
    assert math.isnan(m["completion_time"])


def test_episode_metrics_dict_and_object():
    T = 101
    t = np.arange(T) * DT
    pos = np.zeros((T, 3))
    pos[:, 2] = -0.01 * t / t[-1]  # 10 mm straight down
    force = np.zeros((T, 3))
    force[50] = [0.0, 0.0, 5.0]
    force_true = force * 0.8
    tr = _traj(T, pos=pos, force=force)
    tr["force_true"] = force_true
    goal = np.array([0.0, 0.0, -0.012])
    m = episode_metrics(tr, goal, success=True, success_time=0.08)
    assert m["success"] is True
    assert m["final_distance"] == pytest.approx(0.002)
    assert m["path_length"] == pytest.approx(0.01)
    assert m["peak_force"] == pytest.approx(5.0)
    assert m["peak_force_true"] == pytest.approx(4.0)
    assert m["completion_time"] == pytest.approx(0.08)
    # Success without an explicit time: the episode ended at success -> last sample.
    m2 = episode_metrics(SimpleNamespace(**tr), goal, success=True)
    assert m2["completion_time"] == pytest.approx(t[-1])
    m3 = episode_metrics(tr, goal, success=False, success_time=0.08)
    assert math.isnan(m3["completion_time"])
    assert set(m) == {
        "success", "final_distance", "path_length", "peak_force", "peak_force_true", "peak_force_filtered",
        "torque_variation", "rms_acceleration", "rms_acceleration_100hz", "completion_time",
    }
    # The 1 ms spike of 5 N passes the 100 Hz sensor low-pass much reduced.
    assert 0.2 < m["peak_force_filtered"] < 2.5
    assert m["rms_acceleration_100hz"] == 0.0


def test_completion_time_relative_to_start():
    t = 5.0 + np.arange(10) * DT
    assert completion_time(t, 5.004) == pytest.approx(0.004)
    assert math.isnan(completion_time(t, None))
    with pytest.raises(ValueError, match="success_time"):
        completion_time(t, 4.0)


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda: path_length(np.zeros((5, 2))), "pos"),
        (lambda: path_length(np.zeros(3)), "pos"),
        (lambda: path_length(np.zeros((0, 3))), "pos"),
        (lambda: final_distance(np.zeros((5, 3)), np.zeros(2)), "goal"),
        (lambda: peak_force(np.zeros((5, 6))), "force"),
        (lambda: torque_variation(np.zeros(7)), "tau"),
        (lambda: rms_acceleration(np.zeros((5, 4))), "vel"),
        (lambda: rms_acceleration(np.zeros((5, 3)), dt=0.0), "dt"),
        (lambda: path_length(np.full((5, 3), np.nan)), "pos"),
        (lambda: completion_time(np.zeros((3, 1)), 0.0), "t"),
    ],
)
def test_shape_errors(call, name):
    with pytest.raises(ValueError, match=name):
        call()


def test_episode_metrics_validation():
    tr = _traj(10)
    tr["tau"] = np.zeros((9, 7))
    with pytest.raises(ValueError, match="tau"):
        episode_metrics(tr, np.zeros(3), success=False)
    tr = _traj(10)
    del tr["vel"]
    with pytest.raises(ValueError, match="vel"):
        episode_metrics(tr, np.zeros(3), success=False)
    tr = _traj(10)
    tr["t"] = np.arange(10) * 0.016  # a decision-rate log, not the 1 kHz rate
    with pytest.raises(ValueError, match="dt"):
        episode_metrics(tr, np.zeros(3), success=False)


def _row(success, d, ct=None, **kw):
    return {
        "success": success, "final_distance": d, "path_length": 10 * d, "peak_force": 1 + d,
        "torque_variation": d / 10, "rms_acceleration": 2 * d,
        "completion_time": ct if success else float("nan"), **kw,
    }


def test_aggregate_includes_failed_episodes():
    rows = [_row(True, 0.002, 5.0), _row(False, 0.05), _row(True, 0.004, 9.0), _row(False, 0.1)]
    a = aggregate(rows)
    assert a["n_episodes"] == 4
    assert a["success_rate"] == pytest.approx(0.5)
    assert a["final_distance"] == pytest.approx((0.002 + 0.05 + 0.004 + 0.1) / 4)
    assert a["path_length"] == pytest.approx(10 * 0.156 / 4)
    assert a["peak_force"] == pytest.approx(1 + 0.156 / 4)
    assert a["torque_variation"] == pytest.approx(0.0156 / 4)
    assert a["rms_acceleration"] == pytest.approx(2 * 0.156 / 4)
    assert a["completion_time"] == pytest.approx(7.0)  # successful episodes only
    assert "peak_force_true" not in a


def test_aggregate_no_success_and_errors():
    a = aggregate([_row(False, 0.05), _row(False, 0.07)])
    assert a["success_rate"] == 0.0
    assert math.isnan(a["completion_time"])
    with pytest.raises(ValueError, match="rows"):
        aggregate([])
    rows = [_row(True, 0.002, 5.0, peak_force_true=1.0), _row(False, 0.05)]
    with pytest.raises(ValueError, match="peak_force_true"):
        aggregate(rows)


def test_select_best_checkpoint_ties():
    def ep(step, s, d):
        return {"step": step, "success": s, "final_distance": d}

    rows = (
        # step 1000: 2/3 success; step 2000: 3/3; step 3000: 3/3 with smaller distance.
        [ep(1000, True, 0.001), ep(1000, True, 0.001), ep(1000, False, 0.001)]
        + [ep(2000, True, 0.004)] * 3
        + [ep(3000, True, 0.003)] * 3
    )
    assert select_best_checkpoint(rows) == 3000
    # Equal success and distance: the earlier step wins, whatever the row order.
    rows2 = [ep(5000, True, 0.003)] * 3 + rows
    assert select_best_checkpoint(rows2) == 3000
    rows3 = [ep(500, True, 0.003)] * 3 + rows
    assert select_best_checkpoint(rows3) == 500
    # Success dominates distance; equal rates with different episode counts still tie.
    rows4 = [ep(10, False, 0.0)] + [ep(20, True, 0.01), ep(20, False, 0.01)]
    rows4 += [ep(30, True, 0.005), ep(30, False, 0.005)] * 2
    assert select_best_checkpoint(rows4) == 30
    with pytest.raises(ValueError, match="final_distance"):
        select_best_checkpoint([{"step": 1, "success": True}])
    with pytest.raises(ValueError, match="eval_rows"):
        select_best_checkpoint([])


# ----------------------------------------------------------------------------- sensor low-pass, 100 Hz A_RMS


def test_sensor_lowpass_dc_gain_and_cutoff():
    T = 4000
    t = np.arange(T) * DT
    # A constant passes unchanged from the first sample (started at rest on it).
    const = np.full((T, 3), 7.5)
    np.testing.assert_allclose(sensor_lowpass(const), const, rtol=0, atol=1e-12)
    # A step settles to its height with the small overshoot of a 2nd-order Butterworth (~4 %).
    step = np.zeros((T, 1))
    step[100:] = 1.0
    y = sensor_lowpass(step)[:, 0]
    assert y[-1] == pytest.approx(1.0, abs=1e-9)
    assert 1.02 < y.max() < 1.06
    # -3 dB at the cutoff, -12 dB per octave above it (steady-state amplitudes).
    def gain(f):
        x = np.sin(2 * np.pi * f * t)[:, None]
        return np.abs(sensor_lowpass(x)[T // 2:, 0]).max()
    assert gain(100.0) == pytest.approx(1 / math.sqrt(2), rel=0.03)
    assert gain(10.0) == pytest.approx(1.0, abs=0.01)
    assert gain(400.0) < 0.08
    with pytest.raises(ValueError, match="cutoff_hz"):
        sensor_lowpass(const, cutoff_hz=600.0)


def test_peak_force_filtered_keeps_slow_contact_and_cuts_spikes():
    T = 2000
    f = np.zeros((T, 3))
    f[500:1500, 2] = 10.0          # a 1 s press of 10 N
    f[1000, 0] = 200.0             # plus a 1 ms 200 N spike
    assert peak_force(f) == pytest.approx(np.hypot(200.0, 10.0))
    pf = peak_force_filtered(f)
    assert 10.0 < pf < 60.0


def test_rms_acceleration_coarse_is_the_decimated_metric():
    rng = np.random.default_rng(0)
    v = np.cumsum(rng.normal(0, 1e-3, (1001, 3)), axis=0)
    assert rms_acceleration_coarse(v) == pytest.approx(rms_acceleration(v[::10], dt=0.01), rel=1e-12)
    # A micro-bounce at the sampling rate (velocity oscillating at 100 Hz, 1 mm/s) is what the
    # 1 kHz figure sees (2 pi 100 Hz * 1 mm/s / sqrt 2 ~ 0.44 m/s^2) and 100 Hz samples do not.
    t = np.arange(2001) * DT
    bounce = np.zeros((2001, 3))
    bounce[:, 2] = 1e-3 * np.sin(2 * np.pi * 100.0 * t)
    assert rms_acceleration(bounce) == pytest.approx(2 * np.pi * 100.0 * 1e-3 / math.sqrt(2), rel=0.03)
    assert rms_acceleration_coarse(bounce) < 1e-9
    with pytest.raises(ValueError, match="multiple"):
        rms_acceleration_coarse(v, dt=0.003)


def test_compiled_lowpass_equals_its_python_loop():
    """The biquad runs compiled where numba is installed: the same arithmetic as the plain-Python
    loop it falls back to, so both give the same bits."""
    from parl.evaluation import metrics as M

    kernel = getattr(M._biquad, "py_func", M._biquad)
    x = np.random.default_rng(3).standard_normal((3000, 3)) * 20.0 + 5.0
    y_fast = M.sensor_lowpass(x)
    y_py = np.empty_like(x)
    kernel(x, *M.butterworth2(M.SENSOR_LOWPASS_HZ, M.CONTROL_DT), y_py)
    np.testing.assert_array_equal(y_fast, y_py)


def test_torque_variation_splits_at_the_decision_boundaries():
    """Changes into ticks 4, 8 (decisions of 4 ticks from tick 0) are the boundary's; the split's
    parts recombine into D_tau."""
    from parl.evaluation.metrics import torque_variation, torque_variation_at_decisions
    tau = np.zeros((10, 7))
    tau[4:] += 1.0          # a jump into tick 4: a decision boundary
    tau[6:] += 0.5          # a smaller one into tick 6: between boundaries
    out = torque_variation_at_decisions(tau, 4)
    assert out["tau_var_boundary"] == pytest.approx(0.5)          # ticks 4 and 8: (1 + 0) / 2
    assert out["tau_var_between"] == pytest.approx(0.5 / 7)       # 7 other changes, one of 0.5
    assert out["tau_var_boundary_share"] == pytest.approx(1 / 1.5)
    d = torque_variation(tau)
    assert d == pytest.approx((2 * out["tau_var_boundary"] + 7 * out["tau_var_between"]) / 9)
    no_boundary = torque_variation_at_decisions(tau, 2000)
    assert np.isnan(no_boundary["tau_var_boundary"]) and no_boundary["tau_var_between"] == pytest.approx(d)
