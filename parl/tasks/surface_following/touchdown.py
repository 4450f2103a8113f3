"""The probe's touchdown on the plate: how hard a landing at a given speed hits, against the
analytic estimate of MuJoCo's soft contact (parl.sim.contact_estimates).

The task ends an episode at the first 1 kHz tick with the normal force over force_abort, and a
landing's first ticks are its largest force: the plate stops the arm's effective mass at the tip
(about 5-8 kg here) within the contact's 20 ms time constant. So the touchdown speed an interface
allows decides whether it can land without an abort: PA-RL's bounded reference (v_max 30 mm/s)
lands under 30 N, VICES's own bound (2 mm per 16 ms decision, 125 mm/s) does not
(docs/results/surface_following.md, "Touchdown").

    python -m parl.tasks.surface_following.touchdown [--speeds 0.01 0.03 0.06 0.125]
"""
from __future__ import annotations

import argparse

import numpy as np

from parl.evaluation.phases import FIRST_CONTACT_WINDOW_S
from parl.sim.contact_estimates import contact_impedance, contact_masses, landing_estimate
from parl.tasks.surface_following import kernel as K
from parl.tasks.surface_following.rules import SurfaceFollowingConfig
from parl.tasks.surface_following.task import SurfaceFollowingTask

START_ABOVE = 0.010     # m: the target settles this far above the path start, then descends
SETTLE_TICKS = 3000


def frozen_sim():
    """The nominal flat plate, exact estimate, no noise, no abort (the landing is measured whole)."""
    return SurfaceFollowingTask(SurfaceFollowingConfig(frozen_noise=True, timeout=30.0, force_abort=500.0)).make_sim()


def _moving_target(sim, goal, speed):
    """A reference (queried every 10 ms) moving the impedance target from where it is straight
    to `goal` at `speed`, with that velocity as its feed-forward."""
    x = sim.controller.x_d.copy()

    def ref(p, v):
        nonlocal x
        step = goal - x
        n = float(np.linalg.norm(step))
        if n <= speed * 0.01:
            x = goal.copy()
            return x.copy(), np.zeros(3)
        x = x + step / n * speed * 0.01
        return x.copy(), step / n * speed
    return ref


def touchdown(sim, speed: float) -> dict:
    """The target settles START_ABOVE over the path start, then moves down through the plate at
    `speed` (m/s) with no lead bound (as a motion-command interface's). Returns the tip's normal
    speed at first contact, the peak of the tared F/T force along the tool over the
    FIRST_CONTACT_WINDOW_S after it (the abort's signal, per tick) and the estimates of that peak
    for the contact's frictionless and sticking effective masses."""
    sim.reset(path_offset=np.zeros(2), estimate_error=np.zeros(2), height_offset=0.0, tilt=0.0)
    P = sim.task.kernel_params
    p0, n = P[K.P0:K.P0 + 3].copy(), P[K.N:K.N + 3].copy()
    sim.advance(SETTLE_TICKS, _moving_target(sim, p0 + START_ABOVE * n, 0.02), 10)
    ref = _moving_target(sim, p0 - 0.04 * n, speed)
    m, d = sim.m, sim.d
    probe = sim.scene.ids.probe_geom
    window = int(round(FIRST_CONTACT_WINDOW_S / sim.dt))
    # far from the plate in chunks, then tick by tick: the state at first contact is what the
    # contact's masses and the landing speed are read from
    gap = float((sim.tip_pos - p0) @ n)
    far = int(max(0.0, gap - 0.002) / speed / sim.dt) // 10 * 10
    if far:
        sim.advance(far, ref, 10)
    touch, force, pens = None, [], []
    for k in range(int(2 * START_ABOVE / speed / sim.dt) + window):
        v_before = float(sim.tip_vel @ n)
        sim.advance(1, ref, 10)
        if touch is None and d.ncon:
            touch, masses, v_touch = k, contact_masses(sim, 0, probe), -v_before
        if touch is not None:
            force.append(float(sim.traj.wrench[sim.traj.n - 1, 2]))
            pens.append(max(-d.contact[i].dist for i in range(d.ncon)) if d.ncon else 0.0)
            if len(force) >= window:
                break
    if touch is None:
        raise RuntimeError(f"touchdown at {speed} m/s: the probe never touched the plate")
    k_peak = int(np.argmax(force))
    tc, solimp = float(m.geom_solref[probe, 0]), m.geom_solimp[probe]
    d_peak = contact_impedance(solimp, pens[k_peak])
    est = [landing_estimate(v_touch, mc, tc, d_peak, float(solimp[1])) for mc in masses]
    return {"reference_speed_mm_s": 1e3 * speed, "landing_speed_mm_s": 1e3 * v_touch,
            "peak_N": force[k_peak], "peak_ms_after_touch": float(k_peak),
            "m_contact_frictionless_kg": masses[0], "m_contact_sticking_kg": masses[1],
            "estimate_frictionless_N": est[0], "estimate_sticking_N": est[1]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m parl.tasks.surface_following.touchdown",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--speeds", nargs="+", type=float, default=[0.01, 0.03, 0.06, 0.09, 0.125],
                    help="reference speeds, m/s (default 0.01 0.03 0.06 0.09 0.125)")
    a = ap.parse_args(argv)
    bad = [s for s in a.speeds if not 0.001 <= s <= 0.5]
    if bad:
        ap.error(f"--speeds {bad}: allowed: 0.001-0.5 m/s")
    sim = frozen_sim()
    print("| reference speed (mm/s) | landing speed (mm/s) | peak F/T force (N) | at (ms after touch) | "
          "estimate, frictionless - sticking mass (N) | masses (kg) |")
    print("|---|---|---|---|---|---|")
    for s in a.speeds:
        r = touchdown(sim, s)
        print(f"| {r['reference_speed_mm_s']:.0f} | {r['landing_speed_mm_s']:.1f} | {r['peak_N']:.1f} | "
              f"{r['peak_ms_after_touch']:.0f} | {r['estimate_frictionless_N']:.1f} - {r['estimate_sticking_N']:.1f} | "
              f"{r['m_contact_frictionless_kg']:.2f} - {r['m_contact_sticking_kg']:.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
