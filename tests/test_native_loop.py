"""The compiled tick loop (parl.sim.native_loop) against the plain Python loop it replaced:
the same MuJoCo calls and kernel in the same order, so trajectories must agree bit for bit."""
import mujoco
import numpy as np
import pytest

from parl.sim.native_loop import record_tick
from parl.sim.world import AdvanceResult
from parl.tasks.peg_in_hole.rules import TaskConfig
from parl.tasks.peg_in_hole.task import PegInHoleSim


def advance_python(sim, n_steps, reference, ref_every, integrator=None) -> AdvanceResult:
    """Reference: one Python iteration per tick (ctrl.apply + record_tick), as before the native loop.
    With an integrator: the desired velocity from `reference` is held between queries and the
    BoundedReference steps once per tick (integration at the control rate)."""
    m, d, ctrl, traj, sensor = sim.m, sim.d, sim.controller, sim.traj, sim.sensor
    site = sim.scene.ids.peg_tip
    R_site = d.site_xmat[sim.scene.ids.ft_site].reshape(3, 3)
    c = sim.cfg
    res = AdvanceResult()
    for _ in range(n_steps):
        if sim.tick >= sim.max_ticks:
            res.timeout = True
            break
        mujoco.mj_step1(m, d)
        p = d.site_xpos[site]
        if sim.tick % ref_every == 0:
            sim._p[:] = p
            if integrator is None:
                ctrl.set_target(*reference(sim._p, sim._v))
            else:
                sim._v_cmd[:] = reference(sim._p, sim._v)
        if integrator is not None:
            ctrl.set_target(*integrator.step(sim._v_cmd, p))
        ctrl.apply()
        mujoco.mj_step2(m, d)
        i = traj.n
        finite = record_tick(i, sim.tick * sim.dt, p, ctrl.twist, d.sensordata, sensor.fa, sensor.ta,
                             sim.scene.ids.tool_contact_adr, R_site, sensor.hold_world, sensor.com, ctrl.tau, ctrl.x_d,
                             d.qacc, traj.t, traj.pos, traj.vel, traj.wrench, traj.tau, traj.x_d, traj.contact)
        traj.n = i + 1
        sim.tick += 1
        res.steps += 1
        if not finite:
            res.sim_error = "non-finite acceleration"
            break
        sim.sat_ticks = sim.sat_ticks + 1 if ctrl.saturated else 0
        if sim.sat_ticks >= sim.sat_ticks_limit:
            res.sim_error = "torque limit hit continuously"
            break
        # The success rule written out in plain Python (the compiled one: parl.tasks.peg_in_hole).
        dx, dy, tol = p[0] - sim.goal[0], p[1] - sim.goal[1], c.success_lateral_tol
        if dx * dx + dy * dy <= tol * tol and abs(p[2] - sim.goal[2]) <= c.success_depth_tol:
            sim.inserted_ticks += 1
            if sim.inserted_ticks >= sim.hold_ticks:
                sim.success, sim.success_time, res.success = True, sim.tick * sim.dt, True
                break
        else:
            sim.inserted_ticks = 0
    n = traj.n
    sim._p[:] = traj.pos[n - 1]
    sim._v[:] = traj.vel[n - 1]
    if sim.tick >= sim.max_ticks and not res.success:
        res.timeout = True
    return res


def toward(goal_fn, v=0.03):
    def ref(p, _v):
        g = goal_fn()
        d = g - p
        n = np.linalg.norm(d)
        vel = d / n * min(v, n / 0.05) if n > 1e-9 else np.zeros(3)
        return p + np.clip(d, -0.01, 0.01), vel
    return ref


def run_to_end(sim, advance_chunk):
    """Advance `sim` chunk by chunk until success, timeout or a fault; the per-chunk outcomes."""
    out = []
    while True:
        r = advance_chunk(sim)
        out.append((r.steps, r.success, r.timeout, r.sim_error))
        if r.success or r.timeout or r.sim_error:
            return out


def assert_same_episode(sims, results):
    """Two sims ran bit-identical episodes: outcomes, per-tick trajectories and final state."""
    assert results[0] == results[1]
    a, b = (s.episode_trajectory() for s in sims)
    for k in ("t", "pos", "vel", "wrench_true", "tau", "x_d"):
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    assert sims[0].success == sims[1].success and sims[0].success_time == sims[1].success_time
    assert np.array_equal(sims[0].d.qpos, sims[1].d.qpos) and np.array_equal(sims[0].d.qvel, sims[1].d.qvel)
    return a


@pytest.mark.parametrize("ref_every,chunk,aim_mm", [(10, 2000, 0.0), (16, 16, 0.0), (10, 37, 3.0), (7, 500, -2.0)])
def test_native_loop_matches_python_loop(ref_every, chunk, aim_mm):
    """Free motion, insertion (aim on the axis) or contact and the timeout (aiming aim_mm off the
    axis, beyond the 1.8 mm clearance, lands the peg on the rim); chunk sizes that split
    reference periods."""
    task = TaskConfig(timeout=6.0, success_hold=1.0, frozen_noise=True)
    sims = [PegInHoleSim(task) for _ in range(2)]
    results = []
    for sim, advance in zip(sims, (lambda s, *a: s.advance(*a), advance_python)):
        sim.reset(np.zeros(2), np.zeros(2))
        ref = toward(lambda s=sim: s.goal + np.array([aim_mm * 1e-3, 0.0, -0.002]))
        results.append(run_to_end(sim, lambda s, adv=advance, ref=ref: adv(s, chunk, ref, ref_every)))
    a = assert_same_episode(sims, results)
    # the scenarios really exercised what they are for: centred insertion, contact off-centre
    if aim_mm == 0.0:
        assert sims[0].success
    else:
        assert np.abs(a["wrench_true"][:, :3]).max() > 1.0


def toward_velocity(goal_fn, v=0.05):
    """A desired velocity towards the goal, above v_max far away (the saturation is exercised)."""
    def ref(p, _v):
        d = goal_fn() - p
        n = np.linalg.norm(d)
        return d / n * min(v, 2.0 * n) if n > 1e-9 else np.zeros(3)
    return ref


@pytest.mark.parametrize("ref_every,chunk,aim_mm,l_max", [(10, 2000, 0.0, 0.01), (16, 16, 0.0, None),
                                                          (10, 37, 3.0, 0.01), (16, 23, -3.0, None)])
def test_native_tick_integration_matches_python_loop(ref_every, chunk, aim_mm, l_max):
    """Target integration at every tick (env.bounds.integration: tick): the compiled loop's per-tick
    reference step is bit-identical to BoundedReference.step called per tick from Python, with and
    without the lead bound, in free motion, insertion and contact; and x_d moves by at most
    v_max * 1 ms per tick while the lead bound is inactive (here: always, when it does not apply)."""
    from parl.control.reference import BoundedReference

    task = TaskConfig(timeout=5.0, success_hold=1.0, frozen_noise=True)
    sims = [PegInHoleSim(task) for _ in range(2)]
    results, refs = [], []
    for sim, native in zip(sims, (True, False)):
        sim.reset(np.zeros(2), np.zeros(2))
        ref = BoundedReference(0.03, l_max, sim.ws_low, sim.ws_high, sim.dt)
        ref.reset(sim.tip_pos, sim.tip_pos)
        refs.append(ref)
        goal = toward_velocity(lambda s=sim: s.goal + np.array([aim_mm * 1e-3, 0.0, -0.002]))
        if native:
            results.append(run_to_end(sim, lambda s, goal=goal, ref=ref: s.advance(chunk, goal, ref_every, ref)))
        else:
            results.append(run_to_end(sim, lambda s, goal=goal, ref=ref: advance_python(s, chunk, goal, ref_every, ref)))
    a = assert_same_episode(sims, results)
    np.testing.assert_array_equal(refs[0].x_d, refs[1].x_d)
    np.testing.assert_array_equal(sims[0].controller.xdot_d, sims[1].controller.xdot_d)
    # x_d moves every tick (no 10 / 16 ms plateaus) ...
    step = np.linalg.norm(np.diff(a["x_d"], axis=0), axis=1)
    assert (step[:500] > 0).all()
    # ... by at most v_max * dt per tick whenever the lead bound is not active
    lead = np.linalg.norm(a["x_d"] - a["pos"], axis=1)
    free = lead[1:] < 0.0099 if l_max else np.ones(step.shape, bool)
    assert step[free].max() <= 0.03 * sim.dt * (1 + 1e-9)
    if aim_mm == 0.0:
        assert sims[0].success
    else:
        assert np.abs(a["wrench_true"][:, :3]).max() > 1.0
