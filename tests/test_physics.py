"""Physical acceptance checks of the simulated Panda peg-in-hole world.

Every test drives the real MuJoCo scene through `PegInHoleSim.advance` with a scripted
reference (a target for the Cartesian impedance controller) and asserts on measured numbers:
holding, free-space step response, the tared F/T sensor, centred insertion, resting on the rim,
determinism, the Table I randomization/noise statistics, and a long random-target stress run.
Lengths in metres, forces in N, torques in N m; the physics runs at 1 kHz.
"""
from __future__ import annotations

import mujoco
import numpy as np
import pytest

from parl.replay.validation import toward  # x_d moves toward a target, at most `lead` ahead of the tip
from parl.tasks.peg_in_hole.rules import TaskConfig
from parl.tasks.peg_in_hole.task import PegInHoleSim

DT = 0.001
REF_EVERY = 10                 # reference queried at 100 Hz, impedance torque at 1 kHz
LEAD = 0.010                   # bounded lead of x_d ahead of the tip (K * LEAD = 10 N)
HOLE_RADIUS = 0.0118
PEG_RADIUS = 0.010
CLEARANCE = HOLE_RADIUS - PEG_RADIUS   # 1.8 mm radial
MAX_PENETRATION = 0.0005


def hold_at(target):
    target = np.array(target, dtype=float)
    zero = np.zeros(3)
    return lambda p, v: (target, zero)


def frozen_sim(**task_kw) -> PegInHoleSim:
    return PegInHoleSim(TaskConfig(frozen_noise=True, **task_kw))


def min_contact_dist(d) -> float:
    """Signed distance of the deepest active contact (negative = penetration); +inf if none."""
    if d.ncon == 0:
        return np.inf
    return float(min(d.contact[i].dist for i in range(d.ncon)))


# ---------------------------------------------------------------------------------------------
# 1. Holding the start pose
# ---------------------------------------------------------------------------------------------
def test_hold_start_pose_drift_below_1mm():
    sim = frozen_sim()
    assert np.linalg.norm(sim.m.opt.gravity) == pytest.approx(9.81, abs=0.01)
    assert sim.m.opt.gravity[2] < 0
    sim.reset()
    p0 = sim.tip_pos.copy()
    r = sim.advance(2000, hold_at(p0), REF_EVERY)
    assert r.steps == 2000 and not r.sim_error and not r.timeout
    # Gravity really loads the arm: the raw (untared) sensor carries the peg's weight.
    assert np.linalg.norm(sim.d.sensordata[sim.sensor.fa:sim.sensor.fa + 3]) == pytest.approx(
        sim.scene.payload_mass * 9.81, rel=0.05)
    tr = sim.episode_trajectory()
    drift = np.linalg.norm(tr["pos"] - p0, axis=1)
    assert drift.max() < 1e-3
    assert np.all(np.isfinite(tr["pos"]))
    # The hold needs real torque (gravity is compensated, not absent).
    assert np.abs(tr["tau"][-1]).max() > 1.0


def test_hold_recovers_from_small_disturbance():
    """A small joint-velocity kick at the start decays; the tip is back within 1 mm in 2 s."""
    sim = frozen_sim()
    sim.reset()
    p0 = sim.tip_pos.copy()
    sim.d.qvel[:7] = np.array([0.05, -0.05, 0.05, 0.05, -0.05, 0.05, -0.05])
    r = sim.advance(2000, hold_at(p0), REF_EVERY)
    assert r.steps == 2000 and not r.sim_error
    tr = sim.episode_trajectory()
    err = np.linalg.norm(tr["pos"] - p0, axis=1)
    assert err.max() > 1e-4                      # the kick did move the tip ...
    assert err.max() < 0.02                      # ... by a bounded amount ...
    assert err[-500:].max() < 1e-3               # ... and the hold pulled it back.


# ---------------------------------------------------------------------------------------------
# 2. Free-space step response
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("axis,sign", [(0, 1.0), (2, -1.0)], ids=["x+10mm", "z-10mm"])
def test_free_space_step_response(axis, sign):
    sim = frozen_sim()
    sim.reset()
    p0 = sim.tip_pos.copy()
    step = 0.010
    target = p0.copy()
    target[axis] += sign * step
    r = sim.advance(2000, hold_at(target), REF_EVERY)
    assert r.steps == 2000 and not r.sim_error
    tr = sim.episode_trajectory()
    t, pos = tr["t"], tr["pos"]
    err = np.linalg.norm(pos - target, axis=1)
    # Settled within 0.5 mm from 1.5 s on.
    assert err[t >= 1.5].max() < 0.5e-3
    # Response along the step axis, as a fraction of the step (0 -> 1).
    frac = sign * (pos[:, axis] - p0[axis]) / step
    overshoot = frac.max() - 1.0
    assert overshoot < 0.15
    # Damping matches a near-critically damped design (zeta = 1 for m_eff = 3 kg): not sluggish.
    assert t[np.argmax(frac >= 0.9)] < 0.5
    # No sustained oscillation: the last 0.5 s has peak-to-peak < 0.1 mm on every axis.
    last = pos[t >= t[-1] - 0.5]
    assert np.ptp(last, axis=0).max() < 0.1e-3


# ---------------------------------------------------------------------------------------------
# 3. The tared F/T sensor
# ---------------------------------------------------------------------------------------------
def test_free_hold_tared_force_near_zero():
    sim = frozen_sim()
    sim.reset()
    p0 = sim.tip_pos.copy()
    sim.advance(1000, hold_at(p0), REF_EVERY)
    w = sim.episode_trajectory()["wrench_true"]
    assert np.linalg.norm(w[:, :3], axis=1).max() < 0.3
    assert np.linalg.norm(sim.sensor.read()[:3]) < 0.3


def test_tare_follows_pose_and_orientation():
    """After moving to another position, and after tilting the peg 20 deg, a hold reads ~0."""
    sim = frozen_sim()
    sim.reset()
    p0 = sim.tip_pos.copy()
    target = p0 + np.array([0.04, -0.03, 0.03])
    sim.advance(2000, toward(target), REF_EVERY)
    assert np.linalg.norm(sim.tip_pos - target) < 1e-3
    n0 = sim.episode_trajectory()["t"].size
    sim.advance(500, hold_at(target), REF_EVERY)
    w = sim.episode_trajectory()["wrench_true"][n0:]
    assert np.linalg.norm(w[:, :3], axis=1).max() < 0.3

    # Tilt: the tare must be computed for the current sensor orientation.
    a = np.deg2rad(20.0)
    rot_x = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    sim.controller.set_orientation(rot_x @ sim.R_start)
    sim.advance(2000, hold_at(target), REF_EVERY)
    R = sim.d.site_xmat[sim.scene.ids.ft_site].reshape(3, 3)
    tilt = np.degrees(np.arccos(np.clip(-R[2, 2], -1.0, 1.0)))   # sensor z vs world -z
    assert tilt == pytest.approx(20.0, abs=2.0)
    raw = sim.d.sensordata[sim.sensor.fa:sim.sensor.fa + 3].copy()
    weight = sim.scene.payload_mass * 9.81
    # The raw reading has a lateral weight component (so the tare does real work) ...
    assert np.hypot(raw[0], raw[1]) > 0.5 * weight * np.sin(a)
    n1 = sim.episode_trajectory()["t"].size
    sim.advance(500, hold_at(target), REF_EVERY)
    w = sim.episode_trajectory()["wrench_true"][n1:]
    # ... and the tared reading is ~0.
    assert np.linalg.norm(w[:, :3], axis=1).max() < 0.3
    assert np.linalg.norm(w[:, 3:], axis=1).max() < 0.03


def test_press_on_block_top_reads_stiffness_times_depth():
    sim = frozen_sim()
    sim.reset(hole_offset=np.array([0.04, 0.0]), estimate_error=np.zeros(2))   # solid block below
    p0 = sim.tip_pos.copy()
    top = sim.hole_top[2]
    depth = 0.005
    target = np.array([p0[0], p0[1], top - depth])
    r = sim.advance(3000, toward(target), REF_EVERY)
    assert r.steps == 3000 and not r.sim_error
    tr = sim.episode_trajectory()
    last = tr["t"] >= tr["t"][-1] - 0.5
    # The peg rests on the surface (does not sink into the block).
    assert np.abs(tr["pos"][last, 2] - top).max() < 0.5e-3
    k = sim.controller.K[2]
    fz = tr["wrench_true"][last, 2]
    expected = k * depth
    assert fz.mean() == pytest.approx(expected, rel=0.15)
    assert np.abs(fz - expected).max() < 0.15 * expected
    # The push is along the peg: sensor +z, small lateral force.
    assert np.linalg.norm(tr["wrench_true"][last, :2], axis=1).max() < 0.15 * expected


# ---------------------------------------------------------------------------------------------
# 4. Insertion
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("offset", [(0.0, 0.0), (-0.002, 0.0)], ids=["centred", "wall-sliding"])
def test_insertion_without_jamming_or_penetration(offset):
    """Peg over the hole (centred, and off-centre within the clearance so it slides along the
    wall), target at goal depth with bounded lead: it inserts, success after the 2 s hold."""
    sim = frozen_sim()
    sim.reset(hole_offset=np.array(offset), estimate_error=np.zeros(2))
    p0 = sim.tip_pos.copy()
    axis_xy = sim.hole_top[:2].copy()
    top = sim.hole_top[2]
    target = np.array([p0[0], p0[1], sim.goal[2]])
    ref = toward(target)
    d = sim.d
    min_dist, max_lat_in_hole = np.inf, 0.0
    t_entry = t_inserted = None
    r = None
    for _ in range(8000):
        r = sim.advance(1, ref, REF_EVERY)
        p = sim.tip_pos
        t = (sim.tick - 1) * DT          # recorded time of the tick just simulated
        min_dist = min(min_dist, min_contact_dist(d))
        if p[2] < top:
            max_lat_in_hole = max(max_lat_in_hole, float(np.hypot(p[0] - axis_xy[0], p[1] - axis_xy[1])))
            if t_entry is None:
                t_entry = t
        if t_inserted is None and sim.is_inserted():
            t_inserted = t
        if r.success or r.timeout or r.sim_error:
            break
    assert not r.sim_error and not r.timeout
    assert r.success and sim.success
    assert t_entry is not None and t_inserted is not None
    # Success only after a continuous 2 s hold inside the goal region.
    assert sim.success_time - t_inserted >= sim.cfg.success_hold - 1e-9
    assert sim.success_time - t_entry >= sim.cfg.success_hold
    # No jamming: goal depth reached quickly after entering the hole.
    assert t_inserted - t_entry < 1.0
    assert abs(sim.tip_pos[2] - sim.goal[2]) < sim.cfg.success_depth_tol
    # Walls are not penetrated.
    assert max_lat_in_hole <= CLEARANCE + MAX_PENETRATION
    assert min_dist >= -MAX_PENETRATION


# ---------------------------------------------------------------------------------------------
# 5. Off-centre: resting on the rim
# ---------------------------------------------------------------------------------------------
# 3 mm off-centre toward -x is not here: the descent's lateral transient (~1.5 mm toward -x, the
# impedance law does not decouple the arm's Cartesian inertia) brings that peg within the
# clearance and it slides in.
@pytest.mark.parametrize("offset", [(0.003, 0.0), (0.0, 0.003), (0.0, -0.003)],
                         ids=["x+3mm", "y+3mm", "y-3mm"])
def test_off_centre_peg_rests_on_rim_with_lateral_signal(offset):
    sim = frozen_sim()
    sim.reset(hole_offset=np.array(offset), estimate_error=np.zeros(2))
    p0 = sim.tip_pos.copy()
    top = sim.hole_top[2]
    target = np.array([p0[0], p0[1], sim.goal[2]])
    r = sim.advance(3000, toward(target), REF_EVERY)
    assert r.steps == 3000 and not r.sim_error
    assert not r.success and not sim.success
    tr = sim.episode_trajectory()
    # Resting on the rim: never more than 1 mm below the top surface.
    assert tr["pos"][:, 2].min() > top - 1e-3
    assert sim.tip_pos[2] < top + 1e-3                     # and it is down on it, not hovering
    last = tr["t"] >= tr["t"][-1] - 0.5
    w = tr["wrench_true"][last]
    assert w[:, 2].mean() == pytest.approx(sim.controller.K[2] * LEAD, rel=0.2)   # pressing ~10 N
    f_lat = np.linalg.norm(w[:, :2], axis=1).mean()
    torque = np.linalg.norm(w[:, 3:], axis=1).mean()
    # A lateral signal above 3 sigma of the Table I noise (0.2 N, 0.02 N m), measured over the
    # channels the policy sees together: the noise-normalized norm of (f_x, f_y, tau). Friction
    # on the rim partly cancels the normal force's moment about the sensor, so no single channel
    # has to carry it alone.
    snr = np.hypot(f_lat / 0.2, torque / 0.02)
    assert snr > 3.0, (torque, f_lat, snr)


# ---------------------------------------------------------------------------------------------
# 6. Determinism
# ---------------------------------------------------------------------------------------------
def _seeded_run(sim: PegInHoleSim, seed: int) -> dict:
    sim.seed(seed)
    sim.reset()

    def ref(p, v):          # uses the noisy observation, so the rng stream matters too
        g = sim.observe_goal_rel()
        n = float(np.linalg.norm(g))
        return p + (g if n <= LEAD else g * (LEAD / n)), np.zeros(3)

    sim.advance(1500, ref, REF_EVERY)
    tr = sim.episode_trajectory()
    tr["hole_top"] = sim.hole_top.copy()
    tr["goal_hat"] = sim.goal_hat.copy()
    tr["obs"] = np.concatenate([sim.observe_goal_rel(), sim.observe_wrench()])
    return tr


def test_same_seed_identical_different_seed_differs():
    sim_a, sim_b = PegInHoleSim(TaskConfig()), PegInHoleSim(TaskConfig())
    a = _seeded_run(sim_a, 7)
    b = _seeded_run(sim_b, 7)
    a2 = _seeded_run(sim_a, 7)                 # the same instance re-seeded
    c = _seeded_run(sim_a, 8)
    keys = ["t", "pos", "vel", "wrench_true", "wrench", "tau", "x_d", "hole_top", "goal_hat", "obs"]
    for k in keys:
        assert np.array_equal(a[k], b[k]), k
        assert np.array_equal(a[k], a2[k]), k
    assert not np.array_equal(a["hole_top"], c["hole_top"])
    assert not np.array_equal(a["pos"], c["pos"])
    assert not np.array_equal(a["wrench"], c["wrench"])


# ---------------------------------------------------------------------------------------------
# 7. Randomization and noise statistics (Table I)
# ---------------------------------------------------------------------------------------------
def test_reset_randomization_and_observation_noise_statistics():
    sim = PegInHoleSim(TaskConfig())
    c = sim.cfg
    sim.seed(2024)
    n = 1000
    offs, est, gnoise, wnoise = (np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 6)))
    nominal = sim.scene.nominal_hole_pos
    for i in range(n):
        sim.reset()
        offs[i] = sim.hole_top - nominal
        est[i] = sim.goal_hat - sim.goal
        gnoise[i] = sim.observe_goal_rel() - (sim.goal_hat - sim.tip_pos)
        clean = sim.sensor.read().copy()
        wnoise[i] = sim.observe_wrench() - clean
    r = c.hole_offset_range
    # Hole offsets: U(-50, 50) mm per horizontal axis, height unchanged.
    assert np.all(np.abs(offs[:, :2]) <= r)
    assert np.all(offs[:, :2].min(axis=0) < -0.95 * r) and np.all(offs[:, :2].max(axis=0) > 0.95 * r)
    sd_u = 2 * r / np.sqrt(12)
    assert np.all(np.abs(offs[:, :2].mean(axis=0)) < 4 * sd_u / np.sqrt(n))
    assert np.allclose(offs[:, :2].std(axis=0), sd_u, rtol=0.10)
    assert np.all(offs[:, 2] == 0.0)
    # Goal estimation error: N(0, 1.5 mm) on x, y; exactly zero on z.
    assert np.all(np.abs(est[:, :2].mean(axis=0)) < 4 * c.goal_estimate_std / np.sqrt(n))
    assert np.allclose(est[:, :2].std(axis=0), c.goal_estimate_std, rtol=0.10)
    assert np.all(est[:, 2] == 0.0)
    # Per-observation goal-distance noise: std (0.5, 0.5, 0.3) mm, zero mean.
    gstd = np.asarray(c.goal_obs_noise_std)
    assert np.allclose(gnoise.std(axis=0), gstd, rtol=0.10)
    assert np.all(np.abs(gnoise.mean(axis=0)) < 4 * gstd / np.sqrt(n))
    # F/T noise: 0.2 N per force axis, 0.02 N m per torque axis, zero mean.
    wstd = np.array([c.force_noise_std] * 3 + [c.torque_noise_std] * 3)
    assert np.allclose(wnoise.std(axis=0), wstd, rtol=0.10)
    assert np.all(np.abs(wnoise.mean(axis=0)) < 4 * wstd / np.sqrt(n))


# ---------------------------------------------------------------------------------------------
# 8. Stress: 60 s of random targets
# ---------------------------------------------------------------------------------------------
def test_random_target_stress_torque_limits_and_finite():
    """60 s of targets drawn uniformly in the workspace, x_d jumping to each one every 0.5 s
    (no lead bound: the harshest reference), with randomized holes and noise."""
    sim = PegInHoleSim(TaskConfig(timeout=60.0, success_hold=59.0))
    sim.seed(11)
    target_rng = np.random.default_rng(12)
    lim = sim.scene.torque_limits
    low, high = sim.ws_low, sim.ws_high
    state = {"target": None}
    switch = int(round(0.5 / DT))
    zero = np.zeros(3)

    def ref(p, v):
        if sim.tick % switch == 0 or state["target"] is None:
            state["target"] = target_rng.uniform(low, high)
        return state["target"], zero

    covered, episodes, saturated = 0, 0, 0
    while covered < 60000:
        sim.reset()
        episodes += 1
        r = sim.advance(60000 - covered, ref, REF_EVERY)
        assert not r.sim_error, r.sim_error
        tr = sim.episode_trajectory()
        covered += tr["t"].size
        for k in ("pos", "vel", "wrench_true", "wrench", "tau", "x_d"):
            assert np.all(np.isfinite(tr[k])), k
        assert np.all(np.abs(tr["tau"]) <= lim + 1e-9)
        saturated += int(np.sum(np.any(np.abs(tr["tau"]) >= lim - 1e-9, axis=1)))
        assert np.all(np.isfinite(sim.d.qpos)) and np.all(np.isfinite(sim.d.qvel))
        assert np.all(np.abs(sim.d.actuator_force[:7]) <= lim + 1e-9)
        # Stays near the workspace: the targets are inside it.
        assert np.all(tr["pos"] >= low - 0.03) and np.all(tr["pos"] <= high + 0.03)
    assert covered >= 60000
    assert episodes <= 30
    # The run did drive the controller into its torque limits (so the limit check is not idle).
    assert saturated > 0


# ---------------------------------------------------------------------------------------------
# 9. Contact fidelity (issue #13): block geometry, press-and-slide, landing, penetration
# ---------------------------------------------------------------------------------------------
def _make_scene_module():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "assets" / "make_scene.py"
    spec = importlib.util.spec_from_file_location("make_scene", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod, path.with_name("peg_in_hole.xml")


def test_block_pieces_tile_without_overlap_and_scene_is_current():
    ms, xml = _make_scene_module()
    fig = ms.check_block_tiling()
    assert fig["pieces"] == ms.RING_PIECES + 4
    assert fig["max_pair_overlap_m2"] < 1e-12
    # The committed XML is what make_scene.py writes now (nobody edited one without the other).
    assert xml.read_text() == ms.scene_xml()
    # The check can fail: a ring piece pushed into its neighbour is caught.
    polys = ms.wedge_polygons()
    shifted = [(x + 0.001, y) for x, y in polys[8]]
    inter = ms._clip(shifted, polys[7])          # piece 7 lies on the +x side of piece 8 (at 90 deg)
    assert abs(ms._polygon_area(inter)) > 1e-8


def test_block_geoms_do_not_interpenetrate_by_mujoco_distance():
    from parl.replay.validation import block_geoms, block_min_pair_distance

    sim = frozen_sim()
    assert len(block_geoms(sim.m)) == 32 + 4 + 1
    dist, pair = block_min_pair_distance(sim)
    assert dist >= -1e-6, pair
    # Every ring piece and the peg collide as convex meshes (exact polytope EPA).
    assert all(sim.m.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH for g in block_geoms(sim.m)[:36])
    assert sim.m.geom_type[sim.scene.ids.peg_geom] == mujoco.mjtGeom.mjGEOM_MESH


def test_multiccd_disabled_explicitly():
    sim = frozen_sim()
    assert sim.m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_MULTICCD
    # One contact for a flat press on one piece (multiccd made 4 near-duplicates).
    sim.reset(hole_offset=np.array([0.04, 0.0]), estimate_error=np.zeros(2))
    p0 = sim.tip_pos.copy()
    sim.advance(3000, toward([p0[0], p0[1], sim.hole_top[2] - LEAD]), REF_EVERY)
    assert sim.d.ncon == 1


@pytest.mark.parametrize("name", ["slide_top_x", "slide_top_seams", "slide_into_hole", "slide_ring_tangent",
                                  "slide_ring_diagonal"])
def test_press_and_slide_bounded_force_vertical_top_normals_and_smooth(name):
    """Pressing with the lead bound and sliding at 4 mm/s: the force stays under 2 K l_max, no
    top-face contact with a tilted normal carries force (the overlapping ring boxes made 60-90 N
    peaks and horizontal-normal contacts here), and over the top face the slide is smooth: the
    pressed peg never leaves the surface and A_RMS at 1 kHz stays under 0.1 m/s^2 (a stiff
    first-touch impedance made an 80 Hz lift-off bounce here: 0.4-0.7 m/s^2, hundreds of ticks
    without contact; issue #19)."""
    from parl.replay.validation import LIMITS, SLIDES, press_and_slide

    sim = PegInHoleSim(TaskConfig(frozen_noise=True, timeout=60.0))
    a, b, into = SLIDES[name]
    r = press_and_slide(sim, a, b, into_hole=into)
    bound = 2 * sim.controller.K[2] * LEAD
    assert r["slide_peak_N"] <= bound
    assert r["slide_peak_N"] >= 0.9 * sim.controller.K[2] * LEAD      # it did press (~10 N)
    assert r["top_face_tilted_max_force_N"] <= LIMITS["top_face_tilted_force_N"] == 0.5
    assert np.isfinite(r["landing_peak_N"])
    if into:
        assert r["depth_below_top_mm"] > 15.0
        assert r["lateral_from_axis_mm"] < 1e3 * CLEARANCE + 0.5
    else:
        assert abs(r["depth_below_top_mm"]) < 0.1
        assert r["slide_contact_losses"] == 0
        assert r["slide_rms_acc_1khz"] <= 0.1


def test_stiff_first_touch_impedance_makes_the_sliding_peg_bounce():
    """The check above can fail: with the earlier solimp d0 = 0.95 (stiff at first touch) the
    same slide lifts the peg off the surface again and again (MuJoCo's convex friction model)."""
    from parl.replay.validation import SLIDES, press_and_slide

    sim = PegInHoleSim(TaskConfig(frozen_noise=True, timeout=60.0))
    sim.m.geom_solimp[:, 0] = 0.95
    sim.m.geom_solimp[:, 2] = 0.0002
    r = press_and_slide(sim, *SLIDES["slide_top_x"][:2])
    assert r["slide_contact_losses"] > 50
    assert r["slide_rms_acc_1khz"] > 0.2


def test_landing_peak_matches_contact_spring_estimate():
    """At the 0.03 m/s bound the landing peak is that of a mass m_c meeting MuJoCo's critically
    damped contact spring k = m_c / tc^2: F = 2 v sqrt(k m_c) d/dmax (d: the impedance at the
    peak's penetration, from solimp), between the frictionless
    and the sticking contact mass (+-10 %)."""
    from parl.replay.validation import landing

    r = landing(frozen_sim())
    assert r["landing_speed_mm_s"] == pytest.approx(30.0, rel=0.05)
    assert r["m_contact_frictionless_kg"] < r["m_contact_sticking_kg"]
    assert 0.9 * r["landing_estimate_frictionless_N"] <= r["landing_peak_N"] <= 1.1 * r["landing_estimate_sticking_N"]
    assert r["landing_penetration_mm"] <= 0.3                      # well under the 1.8 mm clearance


@pytest.mark.parametrize("v, v_slide", [(0.03, 0.06), (0.1, 0.15)])
def test_a_sliding_landing_lands_on_its_normal_speed_plus_mu_times_sliding(v, v_slide):
    """Landing while sliding along +x (away from the robot) over the flat top: friction at the
    landing edge adds effective mass, so the peak per unit normal speed is well above the vertical
    landing's (by ~45 % at twice the normal speed); per unit v_n + mu v_t it is the vertical
    landing's per v_n (+-10 %), at the speed bound and at VICES-like speeds. The held-out page's
    landing check reads a landing's peak against the vertical flat-top band on that axis."""
    from parl.replay.validation import landing

    sim = frozen_sim()
    vert, slid = landing(sim, v=v), landing(sim, v=v, v_slide=v_slide)
    assert slid["landing_slide_speed_mm_s"] == pytest.approx(1000 * v_slide, rel=0.1)
    assert vert["landing_slide_speed_mm_s"] < 0.06 * vert["landing_speed_mm_s"]   # (the arm drifts 5 mm/s at 0.1 m/s)
    assert slid["landing_friction"] == pytest.approx(0.3)
    per_vn = vert["landing_peak_N"] / vert["landing_speed_mm_s"]
    assert slid["landing_peak_N"] / slid["landing_speed_mm_s"] > 1.15 * per_vn   # sliding adds normal force
    v_eff = slid["landing_speed_mm_s"] + slid["landing_friction"] * slid["landing_slide_speed_mm_s"]
    assert slid["landing_peak_N"] / v_eff == pytest.approx(per_vn, rel=0.1)


def test_a_sliding_landings_peak_follows_the_arms_friction_coupling_by_direction():
    """Sliding landings in 8 directions at a bounded policy's touch velocity: the friction at the
    peg's landing edge turns the arm, so the peak over the vertical landing's follows the coupling
    (A_nn + R) / (n^T A (n + mu t_f) + R) of the arm's mobility at the contact: within 10 % where
    friction adds effective mass, in the same rank order everywhere, and well under the vertical
    landing sliding toward the robot (-x), the cluster under the held-out page's band."""
    from parl.replay.validation import LIMITS, rank_correlation, sliding_directions

    dirs = {int(r["slide_deg"]): r for r in sliding_directions(frozen_sim())}
    assert all(r["v_t_mm_s"] == pytest.approx(24.6, rel=0.05) for r in dirs.values())
    for r in dirs.values():
        if r["coupling"] >= 1.0:
            assert r["over_vertical"] == pytest.approx(r["coupling"], rel=LIMITS["direction_coupling_rel"])
    over, coupling = ([r[k] for r in dirs.values()] for k in ("over_vertical", "coupling"))
    assert rank_correlation(over, coupling) >= LIMITS["direction_rank_correlation"]
    assert dirs[0]["over_vertical"] > 1.15 and dirs[180]["over_vertical"] < 0.7 and dirs[180]["coupling"] < 0.85
    assert abs(dirs[90]["over_vertical"] - 1.0) < 0.1                   # sliding across the arm's plane


def test_static_penetration_under_10N_press():
    from parl.replay.validation import static_penetration

    r = static_penetration(frozen_sim())
    assert r["press_force_10N_N"] == pytest.approx(10.0, rel=0.05)
    assert 0.0 < r["static_penetration_mm"] <= 0.1


def test_validation_cli_judges_the_basic_figures():
    """python -m parl.replay.validation gives every basic figure a verdict: the figures measured at
    the time of writing pass, and each one pushed past its limit fails its own check."""
    from parl.replay.validation import basic_checks

    good = {"hold_drift_mm": 0.0, "free_hold_force_N": 0.0, "step_final_error_mm": 0.046,
            "step_overshoot_pct": 5.1, "press_force_N": 4.983, "press_expected_N": 4.983,
            "insert_success": True, "insert_success_time_s": 2.659, "insert_max_penetration_mm": 0.0,
            "rim_normal_force_N": 9.99, "rim_inserted": False}
    assert all(ok for _, ok, _ in basic_checks(good))
    bad = {"hold_drift_mm": 1.5, "free_hold_force_N": 0.5, "step_final_error_mm": 0.8, "step_overshoot_pct": 20.0,
           "press_force_N": 3.0, "insert_success": False, "insert_max_penetration_mm": 0.7, "rim_inserted": True}
    for k, v in bad.items():
        verdicts = basic_checks({**good, k: v})
        assert sum(not ok for _, ok, _ in verdicts) == 1, k


def test_contact_impedance_matches_mujoco():
    """contact_estimates.contact_impedance (used by the landing estimate) equals the impedance MuJoCo
    itself put on the contact rows (efc_KBIP[:, 2]) at their penetrations."""
    from parl.sim.contact_estimates import contact_impedance

    sim = frozen_sim()
    sim.reset(hole_offset=np.array([0.04, 0.0]), estimate_error=np.zeros(2))
    p0 = sim.tip_pos.copy()
    seen = []
    for depth in (0.0005, 0.002, LEAD):       # presses of ~0.5, 2 and 10 N: different penetrations
        sim.advance(1500, toward([p0[0], p0[1], sim.hole_top[2] - depth]), REF_EVERY)
        assert sim.d.ncon >= 1
        for i in range(sim.d.ncon):
            c = sim.d.contact[i]
            solimp = sim.m.geom_solimp[sim.scene.ids.peg_geom]
            seen.append(-c.dist)
            assert contact_impedance(solimp, -c.dist) == pytest.approx(sim.d.efc_KBIP[c.efc_address, 2], abs=1e-9)
    width = float(sim.m.geom_solimp[sim.scene.ids.peg_geom, 2])
    assert 0 < min(seen) and max(seen) < width and max(seen) - min(seen) > 0.2 * width   # on the ramp, not its ends
