"""The compiled tick loop (parl.sim.native_loop) against the plain Python loop it replaced:
the same MuJoCo calls and kernel in the same order, so trajectories must agree bit for bit."""
import mujoco
import numpy as np
import pytest

from parl.sim.native_loop import record_tick
from parl.sim.task import AdvanceResult, PegInHoleSim, TaskConfig


def advance_python(sim, n_steps, reference, ref_every) -> AdvanceResult:
    """Reference: one Python iteration per tick (ctrl.apply + record_tick), as before the native loop."""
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
            ctrl.set_target(*reference(sim._p, sim._v))
        ctrl.apply()
        mujoco.mj_step2(m, d)
        i = traj.n
        flag = record_tick(i, sim.tick * sim.dt, p, ctrl.twist, d.sensordata, sensor.fa, sensor.ta, R_site,
                           sensor.hold_world, sensor.com, ctrl.tau, ctrl.x_d, d.qacc, traj.t, traj.pos, traj.vel,
                           traj.wrench, traj.tau, traj.x_d, sim.goal, c.success_lateral_tol, c.success_depth_tol)
        traj.n = i + 1
        sim.tick += 1
        res.steps += 1
        if flag == 2:
            res.sim_error = "non-finite acceleration"
            break
        sim.sat_ticks = sim.sat_ticks + 1 if ctrl.saturated else 0
        if sim.sat_ticks >= sim.sat_ticks_limit:
            res.sim_error = "torque limit hit continuously"
            break
        if flag == 1:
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
        out = []
        while True:
            r = advance(sim, chunk, ref, ref_every)
            out.append((r.steps, r.success, r.timeout, r.sim_error))
            if r.success or r.timeout or r.sim_error:
                break
        results.append(out)
    assert results[0] == results[1]
    a, b = (s.episode_trajectory() for s in sims)
    for k in ("t", "pos", "vel", "wrench_true", "tau", "x_d"):
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    assert sims[0].success == sims[1].success and sims[0].success_time == sims[1].success_time
    assert np.array_equal(sims[0].d.qpos, sims[1].d.qpos) and np.array_equal(sims[0].d.qvel, sims[1].d.qvel)
    # the scenarios really exercised what they are for: centred insertion, contact off-centre
    if aim_mm == 0.0:
        assert sims[0].success
    else:
        assert np.abs(a["wrench_true"][:, :3]).max() > 1.0
