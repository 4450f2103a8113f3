"""The surface-following task (parl.tasks.surface_following): its contacts against the analytic
impedance estimate, the F/T sensor against MuJoCo's contact force, no phantom contacts along the
path, the kernel's rules, and the scripted sanity policies (parl.replay.scripted) on it.
The env contract of every interface on it is tests/test_interfaces.py's (parametrised by task)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from parl.tasks.surface_following import kernel as K
from parl.tasks.surface_following.rules import SurfaceFollowingConfig
from parl.tasks.surface_following.task import SurfaceFollowingTask

ROOT = Path(__file__).resolve().parents[1]
STIFFNESS = 1000.0     # N/m, the controller's default translational K (parl.sim.impedance.ImpedanceGains)


@pytest.fixture(scope="module")
def sim():
    return SurfaceFollowingTask(SurfaceFollowingConfig(frozen_noise=True, timeout=30.0)).make_sim()


def ramp_to(sim, goal, speed=0.01):
    """A reference moving the impedance target from where it is to `goal` at `speed` (no impact)."""
    x = sim.controller.x_d.copy()

    def ref(p, v):
        nonlocal x
        step = goal - x
        n = np.linalg.norm(step)
        x = goal.copy() if n <= speed * 0.01 else x + step / n * speed * 0.01
        return x.copy(), np.zeros(3)
    return ref


def path(sim):
    P = sim.task.kernel_params
    return P[K.P0:K.P0 + 3].copy(), P[K.U:K.U + 3].copy(), P[K.N:K.N + 3].copy()


def contacts(sim):
    """[(geom1, geom2, normal (3,), normal force N)] of the current MuJoCo contacts."""
    out, f6 = [], np.zeros(6)
    for i in range(sim.d.ncon):
        c = sim.d.contact[i]
        mujoco.mj_contactForce(sim.m, sim.d, i, f6)
        out.append((int(c.geom1), int(c.geom2), c.frame[:3].copy(), float(f6[0])))
    return out


@pytest.mark.parametrize("tilt", [0.0, 0.02])
@pytest.mark.parametrize("depth", [0.004, 0.012])
def test_press_force_is_the_impedance_estimate_and_the_sensor_reads_it(sim, depth, tilt):
    """Target `depth` below the surface, held: f = K (depth - delta), delta the contact's own
    penetration (MuJoCo's soft contact: solimp width 0.05 mm), so K depth within K * 0.05 mm
    (1.25 % at 4 mm); and the tared F/T force along the tool equals MuJoCo's normal contact force
    (static, so the probe's inertia adds nothing; the normal is within tilt of the tool axis)."""
    sim.reset(path_offset=np.zeros(2), estimate_error=np.zeros(2), height_offset=0.0, tilt=tilt)
    p0, u, n = path(sim)
    res = sim.advance(5000, ramp_to(sim, p0 + 0.02 * u - depth * n), 10)
    assert not (res.task_end or res.sim_error)
    f_tool = sim.traj.wrench[sim.traj.n - 500:sim.traj.n, 2]
    assert np.ptp(f_tool) < 0.02                         # settled (to 0.5 %)
    penetration = -float((sim.tip_pos - p0) @ n)
    assert 0.0 < penetration < 5e-5
    # the push on the plate in the world (+f_z is the push along the tool: the site's z axis)
    R = sim.d.site_xmat[sim.scene.ids.ft_site].reshape(3, 3)
    f = -float((R @ sim.traj.wrench[sim.traj.n - 1, :3]) @ n)
    assert abs(f - STIFFNESS * depth) <= STIFFNESS * 5e-5
    assert f == pytest.approx(STIFFNESS * (depth - penetration), abs=0.01)
    # the task's normal force (along the tool) differs by the tilt's share of the held friction
    assert f_tool[-1] == pytest.approx(f, rel=0.01)
    c = contacts(sim)
    assert len(c) == 1 and {c[0][0], c[0][1]} == {sim.scene.ids.plate_geom, sim.scene.ids.probe_geom}
    assert abs(c[0][2] @ n) > 1 - 1e-9                     # along the plate's normal
    assert f == pytest.approx(c[0][3], rel=2e-3)


def test_touchdown_peak_is_the_soft_contacts_estimate_and_the_speed_bound_lands_under_the_abort():
    """A landing's peak F/T force (per tick, the abort's signal) lies between the analytic
    estimates of MuJoCo's soft contact for the contact's frictionless and sticking masses (the
    peg's landing check: 0.9 x the one to 1.1 x the other), and it grows with the touchdown speed:
    at PA-RL's speed bound (30 mm/s) under force_abort, at VICES's own bound (2 mm per 16 ms
    decision, 125 mm/s) over it. So an interface that lands at its own bound aborts at the touch."""
    from parl.tasks.surface_following.touchdown import frozen_sim, touchdown
    sim, abort = frozen_sim(), SurfaceFollowingConfig().force_abort
    rows = {v: touchdown(sim, v) for v in (0.03, 0.125)}
    for v, r in rows.items():
        assert r["landing_speed_mm_s"] == pytest.approx(1e3 * v, rel=0.15)
        assert 0.9 * r["estimate_frictionless_N"] <= r["peak_N"] <= 1.1 * r["estimate_sticking_N"], r
        assert r["peak_ms_after_touch"] <= 5                       # the landing's first ticks
    assert rows[0.03]["peak_N"] < abort < rows[0.125]["peak_N"]


@pytest.mark.parametrize("tilt", [-0.02, 0.02])
def test_no_phantom_contacts_along_the_path(sim, tilt):
    """In the air 3 mm over the tilted path: MuJoCo's signed distance probe-plate is the analytic
    gap and there is no contact; pressed 8 mm and sliding the whole path at 2 cm/s: every contact
    is probe-plate along the plate's normal, in contact at every tick, the force near K * depth."""
    sim.reset(path_offset=np.array([0.02, -0.01]), estimate_error=np.zeros(2), height_offset=0.001, tilt=tilt)
    p0, u, n = path(sim)
    ids = sim.scene.ids
    fromto = np.zeros(6)
    for s in np.linspace(0.0, sim.task.cfg.path_length, 5):
        sim.advance(3000, ramp_to(sim, p0 + s * u + 0.003 * n, 0.02), 10)
        mujoco.mj_forward(sim.m, sim.d)     # the geometry of the state now (the record is a tick older)
        # the sphere's lowest point over the plane (the tip site, up to r (1 - cos tilt) = 1 um)
        gap = float((sim.d.geom_xpos[ids.probe_geom] - p0) @ n) - 0.005
        assert gap == pytest.approx(0.003, abs=2e-4)
        dist = mujoco.mj_geomDistance(sim.m, sim.d, ids.probe_geom, ids.plate_geom, 0.05, fromto)
        assert dist == pytest.approx(gap, abs=1e-8)
        assert sim.d.ncon == 0
    sim.reset(path_offset=np.array([0.02, -0.01]), estimate_error=np.zeros(2), height_offset=0.001, tilt=tilt)
    sim.advance(6000, ramp_to(sim, p0 - 0.008 * n, 0.02), 10)
    assert contacts(sim)
    goal = p0 + sim.task.cfg.path_length * u - 0.008 * n
    ref = ramp_to(sim, goal, 0.02)
    forces = []
    while (sim.tip_pos - p0) @ u < sim.task.cfg.path_length - 0.003:
        res = sim.advance(10, ref, 10)
        assert not (res.task_end or res.sim_error)
        c = contacts(sim)
        assert c, "lost contact while sliding"
        for g1, g2, normal, _ in c:
            assert {g1, g2} == {ids.plate_geom, ids.probe_geom}
            assert abs(normal @ n) > 1 - 1e-9
        forces.append(sim.traj.wrench[sim.traj.n - 1, 2])
        assert len(forces) < 1000
    forces = np.array(forces[50:])             # after the first 0.5 s of sliding
    assert np.all(np.abs(forces - STIFFNESS * 0.008) < 1.0), (forces.min(), forces.max())


@pytest.mark.parametrize("until", ["touch", "path"])
def test_a_landing_beside_the_path_ends_the_approach_reward_only_under_touch(until):
    """approach_until: pressed on the plate 30 mm beside the path (touched, no progress), the
    approach potential is spent under "touch" (the next decision's reward is 0 however the tip
    moves) and still pays the slide toward the path under "path"; under both, the episode's
    approach reward sums to the start's potential once the tip progresses on the path."""
    cfg = SurfaceFollowingConfig(frozen_noise=True, approach_until=until)
    s = SurfaceFollowingTask(cfg).make_sim()
    task = s.task
    s.reset()
    p0, u, n = path(s)
    side = np.cross(n, u)
    start = -task._rewarded[0]
    total = 0.0
    for goal in (p0 + 0.02 * u + 0.03 * side - 0.006 * n, p0 + 0.02 * u + 0.015 * side - 0.006 * n):
        s.advance(3000, ramp_to(s, goal, 0.02), 10)
        total += (r := task.reward(s.tip_pos, False))
    assert task.touched and task.progress == 0.0
    assert (r == 0.0) if until == "touch" else (r > 0.5), r      # the second leg: 15 mm toward the path
    s.advance(4000, ramp_to(s, p0 + 0.04 * u - 0.006 * n, 0.02), 10)   # onto the path and along it
    total += task.reward(s.tip_pos, False)
    assert task.progress > 0.0
    approach = total - cfg.reward_scale * (task.progress + task.band_progress) / cfg.path_length
    assert approach == pytest.approx(cfg.reward_scale * start, abs=1e-9)


def test_kernel_progress_band_and_abort(sim):
    """Progress only in contact and only grows; the targets move along their paths; a force above
    force_abort ends the episode."""
    task = sim.task
    sim.reset(path_offset=np.zeros(2), estimate_error=np.array([0.001, -0.002]), height_offset=0.002, tilt=0.01)
    p0, u, n = path(sim)
    goal_hat0 = task.goal_hat.copy()
    np.testing.assert_allclose(task.goal, p0 - task.cfg.press_depth * n)
    sim.advance(5000, ramp_to(sim, p0 + 0.03 * u + 0.003 * n), 10)       # in the air over the path
    assert task.progress == 0.0 and not task.touched
    np.testing.assert_array_equal(task.goal_hat, goal_hat0)
    sim.advance(3000, ramp_to(sim, p0 + 0.03 * u - 0.008 * n), 10)       # pressed: 8 N, in the band
    # touching down mid-path covers the skipped path, outside the band (force < 6 N at touch-down)
    assert task.touched and task.progress == pytest.approx(0.03, abs=5e-4)
    assert task.band_progress < 1e-4
    before = task.progress, task.band_progress
    sim.advance(3000, ramp_to(sim, p0 + 0.05 * u - 0.008 * n), 10)       # slide 20 mm pressed
    # short of it by what static friction holds against the spring: at most mu f / K = 2.4 mm
    assert 0.02 - 0.0025 < task.progress - before[0] <= 0.02 + 1e-4
    assert task.band_progress - before[1] == pytest.approx(task.progress - before[0], abs=1e-6)
    s_c = task.progress + task.cfg.lookahead
    np.testing.assert_allclose(task.goal, p0 + s_c * u - task.cfg.press_depth * n, atol=1e-12)
    # goal_hat leads the progress along the estimated path (target_from=estimate), which starts
    # estimate_error x = 1 mm farther along: 1 mm less progress, up to the tilt's share (0.1 mm)
    p0_hat = task.kernel_params[K.P0_HAT:K.P0_HAT + 3]
    s_hat = task.kernel_state[K.PROGRESS_HAT] / K.NM
    assert s_hat == pytest.approx(task.progress - 0.001, abs=2e-4)
    np.testing.assert_allclose(task.goal_hat, p0_hat + (s_hat + task.cfg.lookahead) * np.array([1.0, 0, 0])
                               - [0, 0, task.cfg.press_depth], atol=1e-12)
    before = task.progress
    sim.advance(4000, ramp_to(sim, p0 + 0.01 * u - 0.008 * n), 10)       # back along the path
    assert (sim.tip_pos - p0) @ u < before - 0.02
    assert before <= task.progress < before + 2e-5    # a few um crept on as the target turned
    res = sim.advance(5000, ramp_to(sim, p0 + 0.01 * u - 0.045 * n, 0.02), 10)   # K * 45 mm > 30 N
    assert res.task_end and not res.success
    assert sim.traj.wrench[sim.traj.n - 1, 2] > task.cfg.force_abort


@pytest.mark.parametrize("target_from", ["estimate", "true_path"])
def test_the_robot_sides_target_is_the_kernels(target_from):
    """PathTarget (what the robot runtime computes from the tip and the F/T reading) fed the ticks
    the kernel saw gives the kernel's goal_hat to 1e-12 m and its progress to the nanometre, over
    an approach, a touch-down, a slide, a slide back and a lift-off on an offset, tilted plate with
    an estimate error; under target_from=true_path the kernel's target is not it (that rule reads
    the true path)."""
    from parl.tasks.surface_following.target import PathTarget

    cfg = SurfaceFollowingConfig(frozen_noise=True, timeout=30.0, target_from=target_from)
    s = SurfaceFollowingTask(cfg).make_sim()
    task = s.task
    s.reset(path_offset=np.array([0.01, -0.02]), estimate_error=np.array([0.0015, 0.001]), height_offset=-0.002,
            tilt=0.015)
    p0, u, n = path(s)
    target = PathTarget(cfg.path_length, cfg.lookahead, cfg.press_depth, cfg.track_tol, cfg.contact_force,
                        cfg.contact_zone)
    target.start(task.goal_hat)
    fed, worst, moved = 0, 0.0, set()
    for goal, ticks in [(p0 + 0.02 * u + 0.004 * n, 3000), (p0 + 0.02 * u - 0.008 * n, 2000),
                        (p0 + 0.07 * u - 0.008 * n, 4000), (p0 + 0.03 * u - 0.008 * n, 3000),
                        (p0 + 0.03 * u + 0.01 * n, 2000)]:
        ref = ramp_to(s, goal, 0.02)
        for _ in range(ticks // 10):
            s.advance(10, ref, 10)
            for i in range(fed, s.traj.n):
                target.update(s.traj.pos[i], s.traj.wrench[i, 2])
            fed = s.traj.n
            worst = max(worst, float(np.abs(target.goal - task.goal_hat).max()))
            moved.add(tuple(np.round(task.goal_hat, 6)))
            if target_from == "estimate":
                assert target.progress_nm == task.kernel_state[K.PROGRESS_HAT]
    assert target.touched and target.progress_nm > 0.04 * K.NM and len(moved) > 50
    if target_from == "estimate":
        assert worst < 1e-12
    else:   # the estimate error along the path (1.5 mm) separates the two rules
        assert worst > 1e-3


def test_a_force_reading_above_the_contact_zone_is_no_contact():
    """The probe's inertia reads over contact_force in free space (VICES stopping hard at the
    workspace wall read 0.56-0.61 N 35 mm above the plate, which ended its approach reward): no
    contact there, in the kernel and on the robot side alike; the same reading within
    contact_zone of the estimated surface is the first contact. A policy.json from before the
    field reads no zone (1 m), as its config does."""
    from parl.config_fields import legacy_of
    from parl.tasks.surface_following.target import PathTarget, SurfaceFollowingObserver

    cfg = SurfaceFollowingConfig(frozen_noise=True)
    s = SurfaceFollowingTask(cfg).make_sim()
    task = s.task
    s.reset()
    target = PathTarget(cfg.path_length, cfg.lookahead, cfg.press_depth, cfg.track_tol, cfg.contact_force,
                        cfg.contact_zone)
    target.start(task.goal_hat)
    surface = task.goal_hat + np.array([0.0, 0.0, cfg.press_depth])     # the estimated path start
    wrench = np.array([0.0, 0.0, 0.6, 0.0, 0.0, 0.0])
    for height, touched in [(0.035, False), (cfg.contact_zone + 1e-4, False), (cfg.contact_zone - 1e-4, True)]:
        tip = surface + np.array([0.0, 0.0, height])
        task.kernel(tip, np.zeros(6), wrench, task.kernel_params, task.kernel_state)
        target.update(tip, wrench[2])
        assert bool(task.kernel_state[K.TOUCHED]) == target.touched == touched, height
    np.testing.assert_allclose(target.goal, task.goal_hat, atol=1e-12)
    params = SurfaceFollowingTask(cfg).parameters()
    del params["contact_zone"]
    assert SurfaceFollowingObserver(params).path.contact_zone == legacy_of(SurfaceFollowingConfig)["contact_zone"] == 1.0


def test_the_robot_side_refuses_a_policy_trained_on_the_true_paths_target():
    from parl.tasks.surface_following.target import SurfaceFollowingObserver

    params = SurfaceFollowingTask(SurfaceFollowingConfig()).parameters()
    assert SurfaceFollowingObserver(params).path.length == params["path_length"]
    for bad, match in [({"target_from": "true_path"}, "target_from='true_path'.*allowed: 'estimate'"),
                       ({"lookahead": float("nan")}, r"task.lookahead=nan: allowed: a number in \[0.001, 0.05\]"),
                       ({"path_length": "0.08"}, "task.path_length='0.08'")]:
        with pytest.raises(ValueError, match=match):
            SurfaceFollowingObserver({**params, **bad})
    assert SurfaceFollowingTask(SurfaceFollowingConfig(target_from="true_path")).state_observer is None


def test_sim_robot_ends_its_episode_where_the_task_ends_it():
    """SimRobot (the RobotInterface over the sim) is done when the task's kernel ends the episode
    without a success (here: pressed past force_abort), as the env's episode is: a runtime reading
    it afterwards would see the clock stop mid-period."""
    from parl.deploy.sim_robot import SimRobot

    r = SimRobot(SurfaceFollowingConfig(frozen_noise=True), seed=0)
    r.reset()
    deep = r.read_state().tip_pos - np.array([0.0, 0.0, 0.07])    # K x 50 mm past the surface > 30 N
    for _ in range(500):
        if r.done:
            break
        r.command(deep, np.zeros(3))
    assert r.done and r.result.task_end and not r.result.success
    assert r.read_state().wrench[2] > SurfaceFollowingConfig().force_abort


def test_episode_keywords_are_checked():
    task = SurfaceFollowingTask()
    with pytest.raises(TypeError, match="hole_offset"):
        task.check_episode({"hole_offset": [0, 0]})
    with pytest.raises(ValueError, match="tilt"):
        task.check_episode({"tilt": float("nan")})
    with pytest.raises(ValueError, match="path_offset"):
        task.check_episode({"path_offset": [0.0]})
    with pytest.raises(ValueError, match=r"force_high=2\.0"):
        SurfaceFollowingConfig(force_high=2.0).validate()
    with pytest.raises(ValueError, match=r"task\.tilt_range=0\.5: allowed range"):
        SurfaceFollowingConfig(tilt_range=0.5).validate()


@pytest.fixture(scope="module")
def scripted():
    """One episode per scripted policy, path offset 0 (the 1x1 grid), on a frozen plate and on
    a drawn one (height, tilt, estimate error: seed 0)."""
    from parl.replay.scripted import run_grid

    out = {}
    for name in ("apf_direct", "tcp_vel_force", "apf_hover", "tcp_vel_direct"):
        out[name, "frozen"] = run_grid(name, task=SurfaceFollowingConfig(frozen_noise=True), frozen_noise=True,
                                       grid_mm=(0.0,))[0]
    for name in ("apf_direct", "tcp_vel_force"):
        out[name, "drawn"] = run_grid(name, estimate_error_std=0.001, task=SurfaceFollowingConfig(),
                                      grid_mm=(0.0,))[0]
    return out


@pytest.mark.parametrize("name", ["apf_direct", "tcp_vel_force"])
@pytest.mark.parametrize("plate", ["frozen", "drawn"])
def test_scripted_followers_succeed(scripted, name, plate):
    """PA-RL's field attracting to the task's moving target (its lead bound presses with
    K * l_max-ish wherever the surface is) and a force-controlled TCP-Vel both follow the path."""
    r = scripted[name, plate]
    assert r.success and not r.sim_error and r.success_time < SurfaceFollowingConfig().timeout


def test_scripted_hover_and_overpress_fail(scripted):
    hover, press = scripted["apf_hover", "frozen"], scripted["tcp_vel_direct", "frozen"]
    assert not hover.success and hover.sim_time == pytest.approx(SurfaceFollowingConfig().timeout)   # timed out
    # a velocity law aiming at a goal below the surface keeps pushing its target down: abort
    assert not press.success and press.sim_time < 5.0 and press.peak_force > SurfaceFollowingConfig().force_abort


def test_a_peg_process_does_not_load_it():
    """A process imports a shipped task only when a run names it (parl.tasks.registry.BUILTIN), and
    its metrics are eval.csv columns of its own runs only (Metric.task), imported or not."""
    code = ("import sys; from parl.tasks.registry import task_class; from parl.csv_schema import eval_columns; "
            "task_class(None); loaded = 'parl.tasks.surface_following.task' in sys.modules; "
            "task_class('surface_following'); "
            "print(loaded, eval_columns('peg_in_hole')[-3:], eval_columns('surface_following')[-3:])")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                       env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == ("False ['peak_force_filtered', 'rms_acceleration_100hz', 'sim_error'] "
                                "['path_progress', 'band_path_fraction', 'band_time_fraction']"), p.stdout


def test_the_config_file_is_the_dataclass_defaults():
    """conf/task/surface_following.yaml states every default (what docs/results ran) and no other."""
    from parl.config import compose, task_config

    assert task_config(compose(["task=surface_following"], check=False)) == SurfaceFollowingConfig()


def test_trains_and_logs_its_columns(tmp_path):
    """`python -m parl.main task=surface_following` (smoke): eval.csv ends with the task's columns."""
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1"}
    p = subprocess.run([sys.executable, "-m", "parl.main", "task=surface_following", "action=vices", "experiment=smoke",
                        "budget.amount=2000", "eval.every=2000", "logger=csv", f"hydra.run.dir={tmp_path}"],
                       capture_output=True, text=True, cwd=ROOT, env=env, timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]
    rows = (tmp_path / "eval.csv").read_text().splitlines()
    assert rows[0].split(",")[-3:] == ["path_progress", "band_path_fraction", "band_time_fraction"]
    assert len(rows) >= 2
    # a policy the robot runtime can run: it exports, naming its task and the target's rule
    e = subprocess.run([sys.executable, "-m", "parl.export", str(tmp_path)], capture_output=True, text=True,
                       cwd=ROOT, env=env, timeout=300)
    assert e.returncode == 0, e.stderr[-3000:]
    spec = json.loads((tmp_path / "export_best" / "policy.json").read_text())
    assert spec["task"]["name"] == "surface_following" and spec["task"]["target_from"] == "estimate"
    h = subprocess.run([sys.executable, "-m", "parl.replay.heldout", str(tmp_path), "--trials", "1"],
                       capture_output=True, text=True, cwd=ROOT, env=env, timeout=300)
    assert h.returncode == 0, h.stderr[-3000:]
    out = json.loads((tmp_path / "heldout.json").read_text())
    assert out["protocol"]["task"] == "surface_following" and "not_exported" not in out
    assert "following_duration" in (tmp_path / "heldout.csv").read_text().splitlines()[0].split(",")


def test_the_approach_rule_defaults_to_path_and_older_configs_read_touch():
    """approach_until: today's default is path; a config written before the field (every surface
    run trained at or before commit 52f0c96 without the override) reads touch, the rule it trained on."""
    from parl.config import compose, task_config
    from parl.config_fields import build_dataclass

    assert SurfaceFollowingConfig().approach_until == "path"
    assert task_config(compose(["task=surface_following"], check=False)).approach_until == "path"
    assert build_dataclass("env.task", SurfaceFollowingConfig, {}).approach_until == "touch"
    with pytest.raises(ValueError, match="approach_until.*path.*touch"):
        SurfaceFollowingConfig(approach_until="anywhere").validate()


@pytest.mark.parametrize("target_from", ["estimate", "true_path"])
def test_export_refuses_a_policy_of_the_true_paths_target(target_from):
    """A run config written before target_from existed reads as true_path (its legacy value); the
    export of such a run stops with the reason and nothing else, one of today's builds its spec."""
    from parl.config import compose, env_kwargs
    from parl.config_fields import build_dataclass
    from parl.envs.factory import make_env
    from parl.export import NotExportable, policy_spec

    assert build_dataclass("env.task", SurfaceFollowingConfig, {}).target_from == "true_path"
    cfg = compose(["task=surface_following", "action=apf", f"env.task.target_from={target_from}"])
    env = make_env(**env_kwargs(cfg))
    if target_from == "estimate":
        assert policy_spec(cfg, env, {}, {})["task"]["target_from"] == "estimate"
    else:
        with pytest.raises(NotExportable, match="target_from=true_path.*retrain with env.task.target_from=estimate"):
            policy_spec(cfg, env, {}, {})
