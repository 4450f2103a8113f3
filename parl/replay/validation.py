"""`python -m parl.replay.validation`: the physical checks of the simulated world, as measured
figures (the tests in tests/test_physics.py assert the same scenarios against their limits).

Prints, noise off: start-pose drift, free-space 10 mm step (settling error, overshoot), tared
free-hold force, pressing force vs K * 5 mm, centred insertion (time, deepest penetration),
3 mm off-centre rim contact (wrench signal), and the speed of controller + physics against raw
mj_step in contact, measured in one run.

Each figure above gets a PASS/FAIL line with the limit tests/test_physics.py uses (basic_checks),
and so do the contact-fidelity checks (issue #13); the exit status is 1 if any fails:

* block geometry: no two geoms of the hole block interpenetrate (MuJoCo's own signed distance
  between every pair, >= -1 um) and their footprints tile the block (assets/make_scene.py);
* press at the lead bound (K * l_max = 10 N) and slide at 4 mm/s across the flat top (along x
  over one piece, diagonally across the ring's seams, over the ring pieces past the hole and
  around the rim) and into the hole, landing at the speed bound first: the force never exceeds
  2 * K * l_max, no contact on the top face (more than 1 mm outside the opening) with a normal
  more than 25 deg from vertical carries more than 0.5 N, and over the top face the slide is
  smooth: A_RMS at 1 kHz <= 0.1 m/s^2 and the pressed peg never loses contact for a tick. (With
  a stiff contact at first touch, solimp d0 = 0.95, MuJoCo's convex friction model lifted the
  sliding peg out of contact every ~12 ms -- a normal velocity of the order of mu |v_t| -- and it
  fell back under the full press: an 80 Hz bounce with one-tick 10 N force drops, A_RMS
  0.4-0.7 m/s^2; docs/design.md "First-touch impedance".)
* a landing that slides: the peg's bottom edge lands first (the tool tilts 0.1-0.3 deg), and the
  friction force at that edge turns the arm about its wrist, which moves the edge along the
  normal. How much normal force stops the landing thus depends on the slide's direction: by the
  friction coupling (A_nn + R) / (n^T A (n + mu t_f) + R) of the arm's mobility A = J M^-1 J^T at
  the contact (friction_coupled_mobility; R MuJoCo's regularization). Sliding along +x (away from
  the robot) at 0.06 m/s while descending at 0.03 m/s the peak per unit v_n + mu v_t is the
  vertical landing's per v_n within 10 %. In 8 directions at 17 mm/s down and 25 mm/s across
  (a bounded policy's landing) the peak is 0.52-1.32 x the vertical landing's: within 10 % of the
  coupling where friction adds effective mass (sliding away from the robot or sideways, 1.0-1.34),
  and in the same rank order where it removes some (toward the robot: 0.52 measured, 0.78
  predicted; the friction keeps turning the arm after the first tick). A landing's ratio to its
  speed is only the contact model's where it lands vertically on the flat top;
* landing at the 0.03 m/s speed bound on the flat top: the peak force against the analytic
  estimate of a mass m_c hitting the contact's critically damped spring, F = 2 v sqrt(k m_c)
  (d/dmax) with k = m_c / tc^2 (MuJoCo's soft contact: natural frequency 1/tc, damping ratio 1,
  impedance d = d(r) from solimp at the penetration r of the peak), between m_c for a
  frictionless contact and for a sticking one (the contact-space inverse of J M^-1 J^T, normal
  row), within 10 %;
* penetration under a steady 10 N press and during that landing, against limits well under the
  1.8 mm radial clearance.
"""
from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from parl.evaluation.metrics import peak_force_filtered, rms_acceleration, rms_acceleration_coarse
from parl.evaluation.phases import FIRST_CONTACT_WINDOW_S, sliding_landing_speed
from parl.sim.contact_estimates import contact_impedance, contact_masses, landing_estimate, point_jacobians
from parl.tasks.peg_in_hole.rules import TaskConfig
from parl.tasks.peg_in_hole.scene import hole_vertex_radius
from parl.tasks.peg_in_hole.task import PegInHoleSim

LEAD = 0.010
V_BOUND = 0.03                 # m/s, the reference speed bound (env.bounds.v_max)
SLIDE_SPEED = 0.004            # m/s, press-and-slide tests
SLIDING_LANDING = 0.06         # m/s along x while descending at V_BOUND: a landing sliding at twice its normal speed
# Landings sliding in 8 directions at a bounded policy's touch velocity (PA-RL's held-out landings:
# ~20 mm/s down, ~20 mm/s across): the slide's direction decides how friction couples into the normal.
DIRECTION_LANDING = (0.0172, 0.0246)          # (descent, slide) m/s
SLIDE_DIRECTIONS_DEG = tuple(range(0, 360, 45))
TOP_FACE_MARGIN = 0.001        # contacts farther than this outside the opening count as top face
MAX_TILT_TOP_NORMAL = np.cos(np.radians(25.0))     # |n_z| below this on the top face: a fault
LIMITS = {
    "slide_peak_over_2KL": 1.0,          # peak force / (2 K l_max) while pressing and sliding
    "top_face_tilted_force_N": 0.5,      # largest normal force of a top-face contact with a tilted normal
    "slide_rms_acc_1khz": 0.1,           # m/s^2, A_RMS of a press-and-slide over the top face (smooth sliding)
    "slide_contact_losses": 0,           # ticks of the slide on which the pressed peg lost every contact
    "landing_ratio_low": 0.9,            # measured landing peak / frictionless estimate >= this
    "landing_ratio_high": 1.1,           # measured landing peak / sticking estimate <= this
    "static_penetration_mm": 0.1,        # under a steady 10 N press
    "landing_penetration_mm": 0.3,       # transient, landing at the speed bound
    "sliding_landing_ratio": 0.1,        # |sliding peak / (v_n + mu v_t) over vertical peak / v_n - 1|
    "block_min_pair_distance_m": -1e-6,  # signed distance between any two block geoms
    "direction_coupling_rel": 0.1,       # |peak / vertical peak / friction coupling - 1| where the coupling >= 1
    "direction_rank_correlation": 0.9,   # Spearman correlation of the 8 directions' peaks with their coupling
}


def toward(target, lead=LEAD):
    target = np.asarray(target, dtype=float)
    zero = np.zeros(3)

    def ref(p, v):
        d = target - p
        n = float(np.linalg.norm(d))
        return (target if n <= lead else p + d * (lead / n)), zero
    return ref


def block_geoms(m) -> list[int]:
    hole = m.body("hole").id
    return [g for g in range(m.ngeom) if m.geom_bodyid[g] == hole]


def block_min_pair_distance(sim: PegInHoleSim) -> tuple[float, str]:
    """Smallest signed distance (MuJoCo's mj_geomDistance, convex hulls) between any two geoms
    of the hole block, and the pair: negative means they interpenetrate."""
    m, d = sim.m, sim.d
    mujoco.mj_forward(m, d)
    gs = block_geoms(m)
    worst, pair = np.inf, ""
    fromto = np.zeros(6)
    for i, a in enumerate(gs):
        for b in gs[i + 1:]:
            dist = mujoco.mj_geomDistance(m, d, a, b, 0.01, fromto)
            if dist < worst:
                worst, pair = dist, f"{m.geom(a).name}/{m.geom(b).name}"
    return float(worst), pair


def _lead_clamped(target, p):
    d = target - p
    n = float(np.linalg.norm(d))
    return target if n <= LEAD else p + d * (LEAD / n)


def press_and_slide(sim: PegInHoleSim, start_off, end_off, into_hole: bool = False,
                    speed: float = SLIDE_SPEED, settle: float = 1.0) -> dict:
    """Hole at the nominal pose. The peg moves in free space over hole_top + start_off (1.5 s),
    descends at the speed bound until it touches, presses with the lead bound (x_d l_max below
    the tip: K l_max = 10 N) for `settle` s, then x_d slides to end_off at `speed` (into_hole:
    x_d stays l_max below the tip, down to the goal depth, so the peg drops in when it reaches
    the opening). Contacts are read every tick. Returns peak forces of the landing and of the
    slide (noise-free sensor), the top-face contacts with a tilted normal, A_RMS of the slide
    phase at 1 kHz and from 100 Hz samples, the ticks of the slide without any contact, and where
    the peg ended."""
    sim.reset(hole_offset=np.zeros(2), estimate_error=np.zeros(2))
    top = sim.hole_top.copy()
    a = top[:2] + np.asarray(start_off, dtype=float)
    b = top[:2] + np.asarray(end_off, dtype=float)
    duration = float(np.linalg.norm(b - a)) / speed
    st = {"z": top[2] + 0.01, "t_land": None}
    zero = np.zeros(3)
    down = np.array([0.0, 0.0, -V_BOUND])

    def ref(p, v):
        t = sim.tick * sim.dt
        if t < 1.5:
            return _lead_clamped(np.r_[a, top[2] + 0.01], p), zero
        st["z"] = max(st["z"] - V_BOUND * 0.01, p[2] - LEAD)
        if st["t_land"] is None:
            return np.r_[a, st["z"]], down
        s = min(max(t - st["t_land"] - settle, 0.0) / duration, 1.0)
        z = max(p[2] - LEAD, sim.goal[2]) if into_hole else st["z"]
        return np.r_[a + s * (b - a), z], zero

    d, peg = sim.d, sim.scene.ids.peg_geom
    rim_radius = opening_radius(sim)
    tilted, worst_tilt_force, losses = 0, 0.0, 0
    f6 = np.zeros(6)
    n_ticks = int(round((1.5 + 1.0 + settle + duration + 1.0) / sim.dt))
    if n_ticks > sim.max_ticks:     # the trajectory buffer holds one timeout's worth of ticks
        raise ValueError(f"press_and_slide needs {n_ticks * sim.dt:.1f} s: build the sim with task.timeout >= that")
    for _ in range(n_ticks):
        r = sim.advance(1, ref, 10)
        if r.sim_error:
            raise RuntimeError(f"press_and_slide: {r.sim_error}")
        if d.ncon and st["t_land"] is None:
            st["t_land"] = sim.tick * sim.dt
        if not d.ncon and st["t_land"] is not None and sim.tick * sim.dt >= st["t_land"] + settle:
            losses += 1     # the pressed peg left the surface for a tick (contact chatter)
        for i in range(d.ncon):
            c = d.contact[i]
            if c.geom1 != peg and c.geom2 != peg:
                continue
            rel = c.pos - top
            if np.hypot(rel[0], rel[1]) > rim_radius + TOP_FACE_MARGIN and abs(rel[2]) < 0.001:
                if abs(c.frame[2]) < MAX_TILT_TOP_NORMAL:
                    tilted += 1
                    mujoco.mj_contactForce(sim.m, d, i, f6)
                    worst_tilt_force = max(worst_tilt_force, float(f6[0]))
    tr = sim.episode_trajectory()
    t = tr["t"]
    f = np.linalg.norm(tr["wrench_true"][:, :3], axis=1)
    tl = st["t_land"] if st["t_land"] is not None else np.inf
    slide = t >= tl + settle
    land = (t >= tl) & (t < tl + settle)
    return {
        "landing_peak_N": float(f[land].max()) if land.any() else float("nan"),
        "slide_peak_N": float(f[slide].max()) if slide.any() else float("nan"),
        "slide_peak_filtered_N": peak_force_filtered(tr["wrench_true"][slide, :3]) if slide.any() else float("nan"),
        "slide_rms_acc_1khz": rms_acceleration(tr["vel"][slide]) if slide.any() else float("nan"),
        "slide_rms_acc_100hz": rms_acceleration_coarse(tr["vel"][slide]) if slide.any() else float("nan"),
        "top_face_tilted_contacts": tilted,
        "top_face_tilted_max_force_N": worst_tilt_force,
        "slide_contact_losses": losses,
        "depth_below_top_mm": 1e3 * float(top[2] - sim.tip_pos[2]),
        "lateral_from_axis_mm": 1e3 * float(np.hypot(*(sim.tip_pos[:2] - top[:2]))),
    }


def opening_radius(sim: PegInHoleSim) -> float:
    """Corner radius of the opening polygon plus the rim chamfer's width (the sim's block)."""
    g = sim.task.geometry
    return hole_vertex_radius(g) + g.chamfer


def friction_coupled_mobility(sim: PegInHoleSim, i: int, slide_velocity) -> tuple[float, float]:
    """Normal mobility (1/kg) of contact i, n^T A n, and with sliding friction mu opposing
    `slide_velocity` (the tip's, m/s), n^T A (n + mu t_f), where A = J M^-1 J^T is the arm's
    translational mobility at the contact point (J its point Jacobian) and t_f the unit friction
    direction. A friction force at the peg's bottom edge turns the arm about its wrist, which
    moves that edge along the normal: depending on the sliding direction it adds normal mobility
    (less force to stop the landing) or takes some away (module docstring)."""
    m, d = sim.m, sim.d
    c = d.contact[i]
    jp, _ = point_jacobians(sim, c.pos, sim.scene.ids.peg_geom)
    X = np.zeros_like(jp)
    mujoco.mj_solveM(m, d, X, jp)
    A = jp @ X.T
    n = np.array(c.frame[:3])
    vt = np.asarray(slide_velocity, float) - n * float(n @ slide_velocity)
    speed = float(np.linalg.norm(vt))
    t_f = -vt / speed if speed > 1e-6 else np.zeros(3)
    return float(n @ A @ n), float(n @ A @ (n + float(c.friction[0]) * t_f))


def landing(sim: PegInHoleSim, v: float = V_BOUND, v_slide: float = 0.0, slide_deg: float = 0.0) -> dict:
    """Descent at the speed bound onto the flat top 40 mm from the hole (x_d moves down at v,
    at most l_max ahead of the tip): peak force (noise-free sensor) against the analytic
    estimate (module docstring), with the contact's effective masses at first touch. With
    v_slide, x_d also moves at that speed along the horizontal direction slide_deg (0: +x, 90: +y),
    and the hole is placed so that the tip lands 45 mm past it, sliding; the normal speed at touch
    (v_n), the sliding speed (v_t), the contact's friction coefficient and its normal mobility
    without and with the sliding friction (friction_coupled_mobility) are returned with it."""
    travel = v_slide * sim.task.cfg.start_height / v   # how far x_d moves along the slide during the descent
    u = np.array([np.cos(np.radians(slide_deg)), np.sin(np.radians(slide_deg))])
    sim.reset(hole_offset=np.array([0.04, 0.0]) if v_slide == 0 else (travel - 0.045) * u, estimate_error=np.zeros(2))
    st = {"x": None}
    vel = np.array([v_slide * u[0], v_slide * u[1], -v])

    def ref(p, _v):
        if st["x"] is None:
            st["x"] = p.copy()
        st["x"] += vel * 0.01
        st["x"][:] = _lead_clamped(st["x"], p)
        return st["x"].copy(), vel

    d = sim.d
    touch, masses, v_touch, v_tan, mu = None, None, None, None, None
    pens = np.zeros(3000)      # deepest penetration per tick, m
    for k in range(3000):
        tip_v = sim.tip_vel.copy()
        sim.advance(1, ref, 10)
        if d.ncon:
            pens[k] = max(-d.contact[i].dist for i in range(d.ncon))
            if touch is None:
                touch, masses, v_touch = k, contact_masses(sim, 0, sim.scene.ids.peg_geom), -float(tip_v[2])
                v_tan, mu = float(np.linalg.norm(tip_v[:2])), float(d.contact[0].friction[0])
                mobility = friction_coupled_mobility(sim, 0, tip_v)
    tr = sim.episode_trajectory()
    f = np.linalg.norm(tr["wrench_true"][:, :3], axis=1)
    peg = sim.scene.ids.peg_geom
    tc = float(sim.m.geom_solref[peg, 0])
    solimp = sim.m.geom_solimp[peg]
    # The peak is damping-dominated: the force of the impedance at the penetration it happens at
    # (solimp ramps from d0 at first touch to dmax at solimp[2] deep; the ramp is shallower than
    # this landing's penetration, so the peak sees d ~ dmax).
    k_peak = touch + int(np.argmax(f[touch:touch + int(round(FIRST_CONTACT_WINDOW_S / sim.dt))]))   # as the phase metrics
    d_peak = contact_impedance(solimp, pens[k_peak])
    est = [landing_estimate(v_touch, mc, tc, d_peak, float(solimp[1])) for mc in masses]
    pen = float(pens.max())
    # MuJoCo's constraint force ~ (reference - free acceleration) / (mobility + R), R = (1 - d) / d
    # times the normal mobility: sliding friction scales the landing's force by this factor
    reg = (1.0 - d_peak) / d_peak * mobility[0]
    coupling = float((mobility[0] + reg) / (mobility[1] + reg))
    return {"landing_speed_mm_s": 1e3 * v_touch, "contact_time_constant_s": tc,
            "m_contact_frictionless_kg": masses[0], "m_contact_sticking_kg": masses[1],
            "k_contact_frictionless_N_m": masses[0] / tc ** 2, "k_contact_sticking_N_m": masses[1] / tc ** 2,
            "landing_slide_speed_mm_s": 1e3 * v_tan, "landing_friction": mu,
            "landing_peak_N": float(f[k_peak]), "landing_estimate_frictionless_N": est[0],
            "landing_estimate_sticking_N": est[1], "landing_penetration_mm": 1e3 * pen,
            "landing_impedance_at_peak": d_peak, "landing_peak_ms_after_touch": float(k_peak - touch),
            "landing_mobility_normal_per_kg": mobility[0], "landing_mobility_sliding_per_kg": mobility[1],
            "landing_friction_coupling": coupling}


def sliding_directions(sim: PegInHoleSim, descent: float = DIRECTION_LANDING[0], slide: float = DIRECTION_LANDING[1],
                       angles=SLIDE_DIRECTIONS_DEG) -> list[dict]:
    """Landings at one touch velocity sliding in each direction of `angles` (degrees from +x): per
    direction, the peak over the vertical landing's at the same descent and the friction coupling
    the arm's mobility predicts for it (landing's landing_friction_coupling)."""
    vertical = landing(sim, v=descent)["landing_peak_N"]
    out = []
    for a in angles:
        r = landing(sim, v=descent, v_slide=slide, slide_deg=float(a))
        out.append({"slide_deg": float(a), "peak_N": r["landing_peak_N"], "over_vertical": r["landing_peak_N"] / vertical,
                    "coupling": r["landing_friction_coupling"], "v_n_mm_s": r["landing_speed_mm_s"],
                    "v_t_mm_s": r["landing_slide_speed_mm_s"], "friction": r["landing_friction"]})
    return out


def rank_correlation(a, b) -> float:
    """Spearman's rank correlation of two equally long sequences (no ties expected)."""
    ra, rb = (np.argsort(np.argsort(np.asarray(x, float))) for x in (a, b))
    return float(np.corrcoef(ra, rb)[0, 1])


def static_penetration(sim: PegInHoleSim) -> dict:
    """Steady press with the lead bound (K l_max = 10 N) on the flat top: penetration (mm)."""
    sim.reset(hole_offset=np.array([0.04, 0.0]), estimate_error=np.zeros(2))
    p0 = sim.tip_pos.copy()
    top = sim.hole_top[2]
    sim.advance(4000, toward([p0[0], p0[1], top - LEAD]), 10)
    d = sim.d
    pen = max([-d.contact[i].dist for i in range(d.ncon)], default=0.0)
    return {"press_force_10N_N": float(np.linalg.norm(sim.sensor.read()[:3])), "static_penetration_mm": 1e3 * pen}


SLIDES = {  # name: (start offset, end offset, into_hole), offsets from the hole axis, m
    "slide_top_x": ((0.045, 0.0), (0.045, 0.035), False),
    "slide_top_seams": ((0.03, -0.03), (0.0, -0.045), False),
    "slide_into_hole": ((0.025, 0.0), (-0.006, 0.0), True),
    "slide_ring_tangent": ((0.018, -0.025), (0.018, 0.025), False),   # peg half over the ring, passing the hole
    "slide_ring_diagonal": ((0.016, 0.0), (0.0, 0.016), False),       # over the ring pieces around the rim
}


def contact_checks(sim: PegInHoleSim | None = None) -> tuple[dict, list[tuple[str, bool, str]]]:
    """The issue-#13 contact-fidelity measurements and their verdicts (name, passed, detail)."""
    sim = sim or PegInHoleSim(TaskConfig(frozen_noise=True, timeout=60.0))
    out, verdicts = {}, []
    dist, pair = block_min_pair_distance(sim)
    out["block_min_pair_distance_m"] = dist
    verdicts.append(("block geoms do not interpenetrate", dist >= LIMITS["block_min_pair_distance_m"],
                     f"min signed distance {dist:.2e} m ({pair}) >= {LIMITS['block_min_pair_distance_m']:.0e}"))
    bound = 2.0 * float(sim.controller.K[2]) * LEAD
    for name, (a, b, into) in SLIDES.items():
        r = press_and_slide(sim, a, b, into_hole=into)
        out.update({f"{name}.{k}": v for k, v in r.items()})
        verdicts.append((f"{name}: peak force <= 2 K l_max", r["slide_peak_N"] <= bound * LIMITS["slide_peak_over_2KL"],
                         f"{r['slide_peak_N']:.2f} N <= {bound:.1f} N"))
        verdicts.append((f"{name}: no tilted normal on the top face carries force",
                         r["top_face_tilted_max_force_N"] <= LIMITS["top_face_tilted_force_N"],
                         f"{r['top_face_tilted_contacts']} contacts, max {r['top_face_tilted_max_force_N']:.2f} N "
                         f"<= {LIMITS['top_face_tilted_force_N']} N"))
        if not into:   # into the hole the peg drops and hits the walls: real accelerations
            verdicts.append((f"{name}: smooth sliding (A_RMS at 1 kHz, no contact lost)",
                             r["slide_rms_acc_1khz"] <= LIMITS["slide_rms_acc_1khz"]
                             and r["slide_contact_losses"] <= LIMITS["slide_contact_losses"],
                             f"{r['slide_rms_acc_1khz']:.3f} m/s^2 <= {LIMITS['slide_rms_acc_1khz']}, "
                             f"{r['slide_contact_losses']} ticks without contact"))
        if into:
            ok = r["depth_below_top_mm"] > 15.0 and \
                r["lateral_from_axis_mm"] < 1e3 * sim.task.geometry.radial_clearance + 0.5
            verdicts.append((f"{name}: the peg ends in the hole", ok,
                             f"{r['depth_below_top_mm']:.1f} mm deep, {r['lateral_from_axis_mm']:.2f} mm off axis"))
    ld = landing(sim)
    out.update(ld)
    lo = ld["landing_peak_N"] / ld["landing_estimate_frictionless_N"]
    hi = ld["landing_peak_N"] / ld["landing_estimate_sticking_N"]
    verdicts.append(("landing peak vs 2 v sqrt(k m_c) (frictionless..sticking m_c, +-10 %)",
                     lo >= LIMITS["landing_ratio_low"] and hi <= LIMITS["landing_ratio_high"],
                     f"{ld['landing_peak_N']:.2f} N in [{ld['landing_estimate_frictionless_N']:.2f}, "
                     f"{ld['landing_estimate_sticking_N']:.2f}] N (ratios {lo:.2f}, {hi:.2f})"))
    sl = landing(sim, v_slide=SLIDING_LANDING)
    out.update({f"sliding_{k}": v for k, v in sl.items()})
    per_v = sl["landing_peak_N"] / sliding_landing_speed(sl["landing_speed_mm_s"], sl["landing_slide_speed_mm_s"],
                                                          sl["landing_friction"])
    rel = per_v / (ld["landing_peak_N"] / ld["landing_speed_mm_s"]) - 1.0
    verdicts.append(("sliding landing: peak per (v_n + mu v_t) as the vertical landing's per v_n (+-10 %)",
                     abs(rel) <= LIMITS["sliding_landing_ratio"],
                     f"{1e3 * per_v:.0f} N s/m at v_n {sl['landing_speed_mm_s']:.1f}, v_t {sl['landing_slide_speed_mm_s']:.1f} "
                     f"mm/s, mu {sl['landing_friction']:.2f} ({rel:+.1%}; peak {sl['landing_peak_N']:.2f} N, "
                     f"{1e3 * sl['landing_peak_N'] / sl['landing_speed_mm_s']:.0f} N s/m per v_n alone)"))
    dirs = sliding_directions(sim)
    out.update({f"direction_{int(r['slide_deg'])}.{k}": v for r in dirs for k, v in r.items() if k != "slide_deg"})
    adds_mass = [r for r in dirs if r["coupling"] >= 1.0]
    worst = max(abs(r["over_vertical"] / r["coupling"] - 1.0) for r in adds_mass)
    rho = rank_correlation([r["over_vertical"] for r in dirs], [r["coupling"] for r in dirs])
    lo = min(dirs, key=lambda r: r["over_vertical"])
    verdicts.append(("sliding landings in 8 directions: where friction adds effective mass the peak over the "
                     "vertical's is the arm's friction coupling (+-10 %)", worst <= LIMITS["direction_coupling_rel"],
                     f"{len(adds_mass)} directions, worst {worst:.1%} (v_n {1e3 * DIRECTION_LANDING[0]:.1f}, "
                     f"v_t {1e3 * DIRECTION_LANDING[1]:.1f} mm/s; x vertical "
                     + ", ".join(f"{int(r['slide_deg'])} deg {r['over_vertical']:.2f}/{r['coupling']:.2f}" for r in dirs) + ")"))
    verdicts.append(("sliding landings in 8 directions: the peaks rank with the coupling",
                     rho >= LIMITS["direction_rank_correlation"],
                     f"Spearman {rho:.2f} >= {LIMITS['direction_rank_correlation']}; lowest {lo['over_vertical']:.2f} x "
                     f"vertical sliding at {int(lo['slide_deg'])} deg (coupling {lo['coupling']:.2f})"))
    verdicts.append(("landing penetration", ld["landing_penetration_mm"] <= LIMITS["landing_penetration_mm"],
                     f"{ld['landing_penetration_mm']:.3f} mm <= {LIMITS['landing_penetration_mm']} mm"))
    sp = static_penetration(sim)
    out.update(sp)
    verdicts.append(("penetration under a 10 N press", sp["static_penetration_mm"] <= LIMITS["static_penetration_mm"],
                     f"{sp['static_penetration_mm']:.3f} mm at {sp['press_force_10N_N']:.2f} N "
                     f"<= {LIMITS['static_penetration_mm']} mm"))
    return out, verdicts


def measure() -> dict:
    sim = PegInHoleSim(TaskConfig(frozen_noise=True, timeout=30.0))
    out = {}
    sim.reset()
    p0 = sim.tip_pos.copy()
    sim.advance(2000, toward(p0), 10)
    tr = sim.episode_trajectory()
    out["hold_drift_mm"] = 1e3 * float(np.abs(tr["pos"] - p0).max())
    out["free_hold_force_N"] = float(np.linalg.norm(tr["wrench_true"][:, :3], axis=1).max())
    sim.reset()
    tgt = p0 + np.array([0.010, 0.0, 0.0])
    sim.advance(2000, toward(tgt, lead=1.0), 10)
    x = sim.episode_trajectory()["pos"][:, 0] - p0[0]
    out["step_final_error_mm"] = 1e3 * abs(0.010 - x[1499])
    out["step_overshoot_pct"] = 100 * max(0.0, x.max() - 0.010) / 0.010
    sim.reset(hole_offset=np.array([0.04, 0.0]))
    top = sim.hole_top[2]
    sim.advance(3000, toward([p0[0], p0[1], top - 0.005], lead=1.0), 10)
    w = sim.episode_trajectory()["wrench_true"][-500:]
    out["press_force_N"] = float(w[:, 2].mean())
    out["press_expected_N"] = float(sim.controller.K[2] * (sim.tip_pos[2] - (top - 0.005)))
    sim.reset()
    pen = 0.0
    n = 0
    while not sim.success and n < 8000:
        sim.advance(1, toward(sim.goal), 10)
        d = sim.d
        if d.ncon:
            pen = min(pen, min(d.contact[i].dist for i in range(d.ncon)))
        n += 1
    out["insert_success"] = bool(sim.success)
    out["insert_success_time_s"] = sim.success_time
    out["insert_max_penetration_mm"] = -1e3 * pen
    sim.reset(hole_offset=np.array([0.0, 0.003]))
    sim.advance(3000, toward([p0[0], p0[1], sim.goal[2]]), 10)
    w = sim.episode_trajectory()["wrench_true"][-500:]
    out["rim_normal_force_N"] = float(w[:, 2].mean())
    out["rim_lateral_force_N"] = float(np.linalg.norm(w[:, :2], axis=1).mean())
    out["rim_torque_Nm"] = float(np.linalg.norm(w[:, 3:], axis=1).mean())
    out["rim_inserted"] = bool(sim.success or sim.tip_pos[2] < sim.hole_top[2] - 0.001)
    # Speed in contact, one run: controller + physics vs raw mj_step from the same state.
    sim.reset(hole_offset=np.array([0.04, 0.0]))
    hold = toward([p0[0], p0[1], top - 0.005], lead=1.0)
    sim.advance(500, hold, 10)
    state = np.empty(mujoco.mj_stateSize(sim.m, mujoco.mjtState.mjSTATE_FULLPHYSICS))
    mujoco.mj_getState(sim.m, sim.d, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    ctrl_rates, raw_rates = [], []
    for _ in range(3):
        sim.max_ticks = sim.tick + 100000
        t = time.perf_counter()
        sim.advance(3000, hold, 10)
        ctrl_rates.append(3000 / (time.perf_counter() - t))
        mujoco.mj_setState(sim.m, sim.d, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        t = time.perf_counter()
        for _ in range(3000):
            mujoco.mj_step(sim.m, sim.d)
        raw_rates.append(3000 / (time.perf_counter() - t))
        mujoco.mj_setState(sim.m, sim.d, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    out["contacts_during_speed_test"] = int(sim.d.ncon)
    out["controller_physics_steps_per_s"] = float(np.median(ctrl_rates))
    out["raw_mj_step_per_s"] = float(np.median(raw_rates))
    out["speed_ratio"] = out["controller_physics_steps_per_s"] / out["raw_mj_step_per_s"]
    return out


def basic_checks(m: dict) -> list[tuple[str, bool, str]]:
    """Verdicts on measure()'s figures, with the limits tests/test_physics.py asserts (there on
    richer per-tick conditions): hold, step response, free-hold tare, pressing force, insertion,
    and a rim contact the wrench sensor resolves (normal force near K x lead, the peg not inside)."""
    press_err = abs(m["press_force_N"] - m["press_expected_N"]) / max(m["press_expected_N"], 1e-9)
    return [
        ("start-pose hold drift < 1 mm over 2 s", m["hold_drift_mm"] < 1.0, f"{m['hold_drift_mm']:.3f} mm"),
        ("free-hold tared force < 0.3 N", m["free_hold_force_N"] < 0.3, f"{m['free_hold_force_N']:.4f} N"),
        ("10 mm step: error after 1.5 s < 0.5 mm", m["step_final_error_mm"] < 0.5, f"{m['step_final_error_mm']:.3f} mm"),
        ("10 mm step: overshoot < 15 %", m["step_overshoot_pct"] < 15.0, f"{m['step_overshoot_pct']:.1f} %"),
        ("press 5 mm below the top: force within 15 % of K x depth", press_err < 0.15,
         f"{m['press_force_N']:.3f} N vs {m['press_expected_N']:.3f} N"),
        ("centred insertion succeeds", bool(m["insert_success"]), "at %.3f s" % m["insert_success_time_s"] if m["insert_success"] else "no success"),
        ("centred insertion: penetration < 0.5 mm", m["insert_max_penetration_mm"] < 0.5,
         f"{m['insert_max_penetration_mm']:.3f} mm"),
        ("3 mm off-centre: rests on the rim with a measurable normal force", (not m["rim_inserted"])
         and m["rim_normal_force_N"] > 1.0, f"{m['rim_normal_force_N']:.2f} N, inserted={m['rim_inserted']}"),
    ]


def main(argv=None) -> int:
    argparse.ArgumentParser(prog="python -m parl.replay.validation",
                            description=__doc__.split("\n\n")[0].split(": ", 1)[1],
                            epilog="Takes no options.").parse_args(argv)
    basics = measure()
    for k, v in basics.items():
        print(f"{k:34s} {v:.4g}" if isinstance(v, float) else f"{k:34s} {v}")
    out, verdicts = contact_checks()
    verdicts = basic_checks(basics) + verdicts
    print("-- contact fidelity (issue #13)")
    return 1 if print_verdicts(out, verdicts) else 0


def print_verdicts(figures: dict, verdicts: list[tuple[str, bool, str]]) -> int:
    """Print the figures, a PASS/FAIL line per check and the count; returns the failures."""
    for k, v in figures.items():
        print(f"{k:48s} {v:.4g}" if isinstance(v, float) else f"{k:48s} {v}")
    failed = 0
    for name, ok, detail in verdicts:
        failed += not ok
        print(f"{'PASS' if ok else 'FAIL'}  {name}: {detail}")
    print(f"{len(verdicts) - failed}/{len(verdicts)} checks passed")
    return failed


if __name__ == "__main__":
    raise SystemExit(main())
