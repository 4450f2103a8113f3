"""Tests for parl.control.reference: the bounds of eqs. bounded_reference_velocity,
target_integration and target_constraints hold for any input sequence."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from parl.control.apf import APFDecoder, APFParams, apf_velocity
from parl.control.reference import BoundedReference, clamp_lead, project_box, sat_norm

TOL = 1e-12
LOW = np.array([-0.10, -0.10, 0.00])
HIGH = np.array([0.10, 0.10, 0.15])


def check_invariants(ref: BoundedReference, p_c: np.ndarray, p_c_inside: bool = True) -> None:
    assert np.linalg.norm(ref.xdot_d) <= ref.v_max + TOL
    assert np.all(ref.x_d >= ref.ws_low) and np.all(ref.x_d <= ref.ws_high)
    if p_c_inside:
        assert np.linalg.norm(ref.x_d - p_c) <= ref.l_max + TOL


# ----------------------------------------------------------------------------- helpers


def test_sat_norm():
    v = np.array([3.0, 4.0, 0.0])
    np.testing.assert_array_equal(sat_norm(v, 10.0), v)
    s = sat_norm(v, 1.0)
    np.testing.assert_allclose(s, [0.6, 0.8, 0.0])
    np.testing.assert_array_equal(sat_norm(np.zeros(3), 1.0), np.zeros(3))
    huge = sat_norm(np.array([1e300, -1e300, 1e300]), 0.03)
    assert np.linalg.norm(huge) == pytest.approx(0.03, rel=1e-15)
    with pytest.raises(ValueError, match="vmax"):
        sat_norm(v, -1.0)


def test_project_box_and_clamp_lead():
    np.testing.assert_array_equal(project_box([-1.0, 0.05, 9.0], LOW, HIGH), [-0.10, 0.05, 0.15])
    p = np.array([0.0, 0.0, 0.1])
    np.testing.assert_allclose(clamp_lead(p + [0.0, 0.0, 0.05], p, 0.01), p + [0.0, 0.0, 0.01])
    np.testing.assert_array_equal(clamp_lead(p + 0.001, p, 0.01), p + 0.001)


def test_free_motion_integrates_saturated_velocity():
    ref = BoundedReference(v_max=0.03, l_max=0.01, ws_low=LOW, ws_high=HIGH, dt=0.01)
    x0 = np.array([0.0, 0.0, 0.05])
    ref.reset(x0)
    x, v = ref.step([0.0, 0.0, -1.0], p_c=x0)  # saturated to 0.03 m/s
    np.testing.assert_allclose(v, [0.0, 0.0, -0.03])
    np.testing.assert_allclose(x, x0 + 0.01 * v)
    np.testing.assert_allclose(ref.xdot_eff, v)
    x, v = ref.step([0.01, 0.0, 0.0], p_c=x)  # below v_max: passes through unchanged
    np.testing.assert_array_equal(v, [0.01, 0.0, 0.0])


def test_lead_constraint_pulls_target_and_workspace_wins_outside():
    ref = BoundedReference(v_max=0.03, l_max=0.01, ws_low=LOW, ws_high=HIGH, dt=0.01)
    ref.reset([0.0, 0.0, 0.05])
    x, _ = ref.step(np.zeros(3), p_c=np.array([0.05, 0.0, 0.05]))  # robot 50 mm away
    np.testing.assert_allclose(x, [0.04, 0.0, 0.05])
    # p_c outside X: x_d stays in X even though the lead bound cannot be met.
    x, _ = ref.step(np.zeros(3), p_c=np.array([0.5, 0.0, 0.05]))
    assert np.all(x <= HIGH) and x[0] == HIGH[0]


def test_reset_projects_and_returns_copy():
    ref = BoundedReference(0.03, 0.01, LOW, HIGH, 0.01)
    x = ref.reset([1.0, -1.0, 0.05])
    np.testing.assert_array_equal(x, [0.10, -0.10, 0.05])
    x[0] = 123.0
    assert ref.x_d[0] == 0.10
    x = ref.reset([0.0, 0.0, 0.10], p_c=[0.0, 0.0, 0.05])
    np.testing.assert_allclose(x, [0.0, 0.0, 0.06])
    np.testing.assert_array_equal(ref.xdot_d, np.zeros(3))


def test_validation():
    with pytest.raises(ValueError, match=r"v_max.*> 0"):
        BoundedReference(0.0, 0.01, LOW, HIGH, 0.01)
    with pytest.raises(ValueError, match=r"l_max"):
        BoundedReference(0.03, -1.0, LOW, HIGH, 0.01)
    with pytest.raises(ValueError, match=r"dt"):
        BoundedReference(0.03, 0.01, LOW, HIGH, float("nan"))
    with pytest.raises(ValueError, match=r"ws_low < ws_high"):
        BoundedReference(0.03, 0.01, HIGH, LOW, 0.01)
    with pytest.raises(ValueError, match=r"ws_low: shape"):
        BoundedReference(0.03, 0.01, LOW[:2], HIGH, 0.01)
    ref = BoundedReference(0.03, 0.01, LOW, HIGH, 0.01)
    with pytest.raises(RuntimeError, match="reset"):
        ref.step(np.zeros(3), np.zeros(3))
    ref.reset(np.zeros(3))
    with pytest.raises(ValueError, match="xdot_desired"):
        ref.step([np.nan, 0.0, 0.0], np.zeros(3))
    with pytest.raises(ValueError, match="p_c"):
        ref.step(np.zeros(3), [0.0, np.inf, 0.0])
    with pytest.raises(ValueError, match="x_d0"):
        ref.reset([0.0, 0.0])


# ----------------------------------------------------------------------------- properties

pos = st.floats(-1.0, 1.0, allow_nan=False)
vec = st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=3, max_size=3).map(np.array)
frac = st.lists(st.floats(0.0, 1.0), min_size=3, max_size=3).map(np.array)
config = st.fixed_dictionaries({
    "v_max": st.floats(1e-4, 10.0),
    "l_max": st.floats(1e-5, 1.0),
    "dt": st.floats(1e-4, 1.0),
})


def inside(u: np.ndarray) -> np.ndarray:
    return LOW + u * (HIGH - LOW)


@settings(max_examples=700, deadline=None)
@given(cfg=config, x0=vec, steps=st.lists(st.tuples(vec, frac), min_size=1, max_size=30))
def test_bounds_hold_for_random_sequences(cfg, x0, steps):
    ref = BoundedReference(ws_low=LOW, ws_high=HIGH, **cfg)
    ref.reset(x0)
    for v, u in steps:
        p_c = inside(u)
        ref.step(v, p_c)
        check_invariants(ref, p_c)


@settings(max_examples=600, deadline=None)
@given(cfg=config, seed=st.integers(0, 2**32 - 1),
       mode=st.sampled_from(["sign_switch", "huge_random", "jumping_pc", "pc_drag"]))
def test_bounds_hold_for_adversarial_sequences(cfg, seed, mode):
    rng = np.random.default_rng(seed)
    ref = BoundedReference(ws_low=LOW, ws_high=HIGH, **cfg)
    ref.reset(rng.uniform(-1e6, 1e6, 3))
    direction = rng.normal(size=3)
    p_c = inside(rng.uniform(size=3))
    for k in range(50):
        if mode == "sign_switch":  # extreme velocity reversing every step
            v = (-1.0) ** k * 1e6 * direction
            p_c = inside(rng.uniform(size=3))
        elif mode == "huge_random":
            v = rng.choice([-1e6, 1e6], size=3) * rng.uniform(0.5, 1.0, 3)
            p_c = inside(rng.uniform(size=3))
        elif mode == "jumping_pc":  # p_c teleports between box corners
            v = 1e6 * rng.normal(size=3)
            p_c = inside(rng.integers(0, 2, size=3).astype(float))
        else:  # p_c moves in small steps, velocity points away from it
            p_c = np.clip(p_c + rng.normal(scale=0.01, size=3), LOW, HIGH)
            v = 1e6 * (ref.x_d - p_c + 1e-9)
        ref.step(v, p_c)
        check_invariants(ref, p_c)


@settings(max_examples=500, deadline=None)
@given(a=st.lists(st.floats(-1, 1), min_size=14, max_size=14).map(np.array), u_goal=frac, u0=frac,
       gain=st.floats(1e-3, 1e3), seed=st.integers(0, 2**32 - 1))
def test_bounds_hold_when_driven_by_apf(a, u_goal, u0, gain, seed):
    rng = np.random.default_rng(seed)
    params = APFDecoder().decode(a)
    goal = inside(u_goal)
    ref = BoundedReference(v_max=0.03, l_max=0.01, ws_low=LOW, ws_high=HIGH, dt=0.01)
    p_c = inside(u0)
    ref.reset(p_c)
    for _ in range(40):
        # The robot lags/jitters around the target; p_c stays inside X.
        p_c = np.clip(p_c + 0.5 * (ref.x_d - p_c) + rng.normal(scale=0.003, size=3), LOW, HIGH)
        ref.step(apf_velocity(p_c, goal, params, gain=gain), p_c)
        check_invariants(ref, p_c)


@settings(max_examples=200, deadline=None)
@given(cfg=config, x0=vec, steps=st.lists(st.tuples(vec, vec), min_size=1, max_size=20))
def test_workspace_holds_even_when_pc_outside(cfg, x0, steps):
    ref = BoundedReference(ws_low=LOW, ws_high=HIGH, **cfg)
    ref.reset(x0)
    for v, p_c in steps:
        ref.step(v, p_c)
        check_invariants(ref, p_c, p_c_inside=False)


def test_apf_reference_with_perfect_tracking_reaches_goal():
    # Closed loop p_c = x_d with the paper-style bounds: moves at <= v_max and settles at the goal.
    # Gaussian weights at their lower bound 0: a pure linear field has no local minima
    # (with active Gaussians it may, as the paper notes, so they are left out here).
    dec = APFDecoder()
    wanted = APFParams(offsets=[[0.0, 0.0, 0.0], [0.03, 0.03, 0.03], [-0.02, 0.0, 0.01]],
                       weights=[0.8, 0.0, 0.0], sigmas=[0.04, 0.01])
    params = dec.decode(dec.encode(wanted))  # the action a scripted policy would send
    goal = np.array([0.02, -0.03, 0.02])  # linear attractor at the goal (offset 0)
    ref = BoundedReference(v_max=0.03, l_max=0.01, ws_low=LOW, ws_high=HIGH, dt=0.01)
    p_c = ref.reset([-0.05, 0.05, 0.12])
    for _ in range(1500):  # 15 s
        p_c, v = ref.step(apf_velocity(p_c, goal, params, gain=0.3), p_c)
        assert np.linalg.norm(v) <= 0.03 + TOL
    assert np.linalg.norm(p_c - goal) < 1e-3


# ----------------------------------------------------------------------------- per-interface bounds, tick integration


def test_bounds_that_do_not_apply_are_infinite():
    ref = BoundedReference(None, None, LOW, HIGH, 0.016)
    assert ref.applies == () and ref.v_max == np.inf and ref.l_max == np.inf
    x0 = np.array([0.0, 0.0, 0.05])
    ref.reset(x0, p_c=x0 + 0.5)               # no lead ball: the start is only projected into X
    np.testing.assert_array_equal(ref.x_d, x0)
    # TCP-Pose's +2 mm increment as a velocity over the 16 ms decision: one jump of exactly 2 mm
    x, v = ref.step([0.125, 0.0, -0.125], p_c=x0 + 0.05)
    np.testing.assert_allclose(x, x0 + [0.002, 0.0, -0.002], rtol=0, atol=1e-15)
    np.testing.assert_allclose(v, [0.125, 0.0, -0.125], rtol=1e-12)
    assert BoundedReference(0.03, None, LOW, HIGH, 0.001).applies == ("v_max",)
    with pytest.raises(ValueError, match="v_max"):
        BoundedReference(float("inf"), None, LOW, HIGH, 0.001)   # "not applied" is None, not inf


tick_config = st.fixed_dictionaries({
    "v_max": st.one_of(st.none(), st.floats(1e-3, 1.0)),
    "l_max": st.one_of(st.none(), st.floats(1e-3, 0.05)),
})


@settings(max_examples=400, deadline=None)
@given(cfg=tick_config, u0=frac, updates=st.lists(st.tuples(vec, frac, st.floats(0.0, 5e-4)), min_size=1, max_size=12),
       every=st.sampled_from([10, 16]))
def test_tick_integration_bounds_and_continuity(cfg, u0, updates, every):
    """The reference stepped at every 1 ms tick from a desired velocity held over `every` ticks
    (any, also huge): the bounds that apply hold at every tick, and the target never steps by
    more than v_max * dt + 2 |dp| (dp: the tip's motion over the tick; non-expansive projections),
    i.e. by at most v_max * dt while the tip stands still or the lead bound does not apply."""
    dt = 0.001
    ref = BoundedReference(ws_low=LOW, ws_high=HIGH, dt=dt, **cfg)
    p_c = inside(u0)
    ref.reset(p_c, p_c)
    for v, u, speed in updates:
        aim = inside(u)
        for _ in range(every):
            p_new = p_c + np.clip(aim - p_c, -speed, speed)     # the tip moves <= speed per tick, in X
            x_old = ref.x_d.copy()
            ref.step(v, p_new)
            dp = np.linalg.norm(p_new - p_c)
            p_c = p_new
            assert np.linalg.norm(ref.xdot_d) <= ref.v_max * (1 + TOL)
            assert np.all(ref.x_d >= LOW) and np.all(ref.x_d <= HIGH)
            assert np.linalg.norm(ref.x_d - p_c) <= ref.l_max * (1 + TOL) + TOL
            step = np.linalg.norm(ref.x_d - x_old)
            if cfg["v_max"] is not None:
                lead_free = cfg["l_max"] is None
                bound = cfg["v_max"] * dt + (0.0 if lead_free else 2.0 * dp)
                assert step <= bound * (1 + 1e-9) + TOL, (step, bound)
            else:                                                 # no saturation: the unsaturated step
                assert step <= np.linalg.norm(v) * dt * (1 + 1e-9) + (2.0 * dp if cfg["l_max"] else 0.0) + TOL


def test_tick_integration_equals_update_jump_in_free_motion():
    """Without active constraints, `every` steps of dt land where one step of every * dt lands."""
    v = np.array([0.02, -0.01, -0.015])
    x0 = np.array([0.0, 0.0, 0.05])
    tick = BoundedReference(0.03, 0.01, LOW, HIGH, 0.001)
    upd = BoundedReference(0.03, 0.01, LOW, HIGH, 0.010)
    tick.reset(x0)
    upd.reset(x0)
    xs = [tick.step(v, x0)[0] for _ in range(10)]
    x_upd, _ = upd.step(v, x0)
    np.testing.assert_allclose(xs[-1], x_upd, rtol=0, atol=1e-15)
    steps = np.linalg.norm(np.diff(np.vstack([x0, *xs]), axis=0), axis=1)
    np.testing.assert_allclose(steps, np.linalg.norm(v) * 0.001, rtol=1e-9)   # a ramp, no jump


# ----------------------------------------------------------------------------- kernel == numpy law
# BoundedReference.step runs the compiled kernel _bounded_step (also called by the native tick
# loop); the law is written once more in numpy (sat_norm, clamp_lead, project_box). Both must give
# the same step. The two norms differ in rounding (math.hypot vs the kernel's scaled sqrt), so
# they agree to a few ulps, not bit for bit: the tolerance is ulps of the largest magnitude
# involved (a position error of one ulp of |x| becomes ulp(|x|) / dt in the velocity).


def numpy_step(x_d, v, p, v_max, l_max, low, high, dt):
    x_new = project_box(clamp_lead(x_d + dt * sat_norm(v, v_max), p, l_max), low, high)
    xdot_eff = (x_new - x_d) / dt
    return x_new, sat_norm(xdot_eff, v_max), xdot_eff


def kernel_step(x_d, v, p, v_max, l_max, low, high, dt):
    from parl.control.reference import _bounded_step

    x_new, xdot_d, xdot_eff = np.zeros(3), np.zeros(3), np.zeros(3)
    assert _bounded_step(x_d, v, p, v_max, l_max, low, high, dt, x_new, xdot_d, xdot_eff) == 0
    return x_new, xdot_d, xdot_eff


def assert_steps_agree(got, ref, x_d, p, dt):
    scale = 1.0 + max(np.abs(x_d).max(), np.abs(p).max(), np.abs(LOW).max(), np.abs(HIGH).max())
    atol_x = 8 * np.finfo(float).eps * scale
    np.testing.assert_allclose(got[0], ref[0], rtol=1e-13, atol=atol_x, err_msg="x_d")
    np.testing.assert_allclose(got[1], ref[1], rtol=1e-12, atol=4 * atol_x / dt, err_msg="xdot_d")
    np.testing.assert_allclose(got[2], ref[2], rtol=1e-12, atol=4 * atol_x / dt, err_msg="xdot_eff")


huge = st.floats(-1e300, 1e300, allow_nan=False, allow_infinity=False)
wide_vec = st.lists(st.one_of(st.floats(-1e6, 1e6, allow_nan=False), huge, st.just(0.0)),
                    min_size=3, max_size=3).map(np.array)
far_pos = st.lists(st.floats(-10.0, 10.0, allow_nan=False), min_size=3, max_size=3).map(np.array)
bound = st.one_of(st.just(np.inf), st.just(0.0), st.floats(1e-6, 10.0))   # inf: bound not applied


@settings(max_examples=1500, deadline=None)
@given(v=wide_vec, x_d=far_pos, p=st.one_of(far_pos, frac.map(inside)),
       v_max=bound, l_max=bound, dt=st.sampled_from([1e-3, 1e-2]) | st.floats(1e-4, 1.0))
def test_compiled_kernel_equals_numpy_law(v, x_d, p, v_max, l_max, dt):
    """Huge and zero velocities, targets and p_c outside the workspace, zero lead and v_max,
    bounds not applied (inf): the kernel gives the numpy law's step."""
    ref = numpy_step(x_d, v, p, v_max, l_max, LOW, HIGH, dt)
    assert_steps_agree(kernel_step(x_d, v, p, v_max, l_max, LOW, HIGH, dt), ref, x_d, p, dt)


@settings(max_examples=300, deadline=None)
@given(cfg=config, apply_v=st.booleans(), apply_l=st.booleans(), x0=vec,
       steps=st.lists(st.tuples(wide_vec, far_pos), min_size=1, max_size=20))
def test_bounded_reference_sequence_equals_numpy_law(cfg, apply_v, apply_l, x0, steps):
    """The stateful class (kernel, buffers updated in place) follows the numpy law step by step."""
    v_max, l_max = (cfg["v_max"] if apply_v else None), (cfg["l_max"] if apply_l else None)
    ref = BoundedReference(v_max, l_max, LOW, HIGH, cfg["dt"])
    x_d = ref.reset(x0)
    for v, p in steps:
        law = numpy_step(x_d, v, p, ref.v_max, ref.l_max, LOW, HIGH, ref.dt)
        got = ref.step(v, p)
        assert_steps_agree((got[0], got[1], ref.xdot_eff), law, x_d, p, ref.dt)
        x_d = got[0]   # continue from the kernel's state, so rounding differences do not accumulate


def test_kernel_refuses_non_finite_input_and_writes_nothing():
    from parl.control.reference import _bounded_step

    out = [np.full(3, 7.0) for _ in range(3)]
    for v, p, code in (([np.nan, 0, 0], [0, 0, 0], 1), ([0, 0, 0], [0, np.inf, 0], 2)):
        assert _bounded_step(np.zeros(3), np.array(v, float), np.array(p, float), 1.0, 1.0,
                             LOW, HIGH, 0.01, *out) == code
        assert all(np.array_equal(o, np.full(3, 7.0)) for o in out)
