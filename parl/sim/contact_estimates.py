"""Analytic estimates of MuJoCo's soft contact, to validate a simulated landing against.

A tool landing at normal speed v meets the contact's critically damped spring (solref: time
constant tc, damping ratio 1, so stiffness k = m_c / tc^2 for the mass m_c the contact stops).
Its peak force is damping-dominated, F = 2 v sqrt(k m_c) = 2 v m_c / tc, scaled by the
impedance at the penetration of the peak over its largest value, d(r) / dmax (solimp). m_c lies
between the contact's frictionless effective mass (1 / A_nn) and its sticking one ((A^-1)_nn),
A = J M^-1 J^T over the contact frame. parl.replay.validation and
parl.tasks.surface_following.touchdown check their tasks' landings against it.
"""
from __future__ import annotations

import mujoco
import numpy as np


def point_jacobians(sim, point, geom: int) -> tuple[np.ndarray, np.ndarray]:
    """Translational and rotational Jacobians (3 x nv) at a world point of the body of `geom`."""
    m, d = sim.m, sim.d
    jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    mujoco.mj_jac(m, d, jp, jr, point, int(m.geom_bodyid[geom]))
    return jp, jr


def contact_masses(sim, i: int, geom: int) -> tuple[float, float]:
    """Effective mass (kg) of contact i along its normal: frictionless (1 / A_nn) and with the
    tangential and torsional directions held (sticking friction: (A^-1)_nn), where
    A = J M^-1 J^T over the contact frame's normal, two tangents and the normal rotation, J at the
    contact point on the body of `geom`."""
    m, d = sim.m, sim.d
    c = d.contact[i]
    jp, jr = point_jacobians(sim, c.pos, geom)
    fr = c.frame.reshape(3, 3)
    J = np.vstack([fr[0] @ jp, fr[1] @ jp, fr[2] @ jp, fr[0] @ jr])
    X = np.zeros_like(J)
    mujoco.mj_solveM(m, d, X, J)
    A = J @ X.T
    return 1.0 / float(A[0, 0]), float(np.linalg.inv(A)[0, 0])


def contact_impedance(solimp, penetration: float) -> float:
    """MuJoCo's constraint impedance d(r) for solimp = (d0, dmax, width, midpoint, power) at
    penetration r >= 0 (engine_core_constraint's getimpedance): d0 at first touch, rising along
    a sigmoid of r / width to dmax at r >= width."""
    d0, dmax, width, mid, power = (float(x) for x in solimp[:5])
    x = min(max(penetration, 0.0) / width, 1.0) if width > 0 else 1.0
    if x >= 1.0:
        return dmax
    if power == 1.0:
        y = x
    elif x <= mid:
        y = x ** power / mid ** (power - 1)
    else:
        y = 1.0 - (1.0 - x) ** power / (1.0 - mid) ** (power - 1)
    return d0 + y * (dmax - d0)


def landing_estimate(v_normal: float, mass: float, tc: float, d: float, dmax: float) -> float:
    """Peak normal force (N) of a landing at v_normal (m/s) on mass `mass` (kg): 2 v m / tc x d / dmax."""
    return 2.0 * v_normal * mass / tc * d / dmax
