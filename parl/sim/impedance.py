"""Cartesian impedance law at the physics rate (compiled numpy kernel, preallocated, no torch).

tau = J_p^T F + J_r^T M + tau_null + tau_bias, clipped to the torque limits, with
    F = K (x_d - p_c) + D (xdot_d - pdot_c)                 (the paper's translational law)
    M = K_r e_R(R_d, R) - D_r omega                         (keeps the tool on its axis)
    tau_null = (I - J^T (J J^T)^-1 J) (k_n (q_n - q) - d_n qdot)  (posture in the null space)
    tau_bias = MuJoCo's qfrc_bias (gravity + Coriolis/centrifugal).
The controller knows nothing about the task: it tracks a target and writes torques. It is
recomputed every physics step (a torque held over substeps would not be an impedance).
The arithmetic runs in one numba kernel: plain numpy costs ~130 us per step in Python overhead.
"""
from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numba
import numpy as np

from parl.config_fields import NON_NEGATIVE, POSITIVE, check_settings, setting
from parl.control.gains import TranslationalGains, damping
from parl.sim.model import NJ


@dataclass
class ImpedanceGains:
    """Fixed gains of the Cartesian impedance controller (SI units)."""

    stiffness: tuple[float, float, float] = setting(
        (1000.0, 1000.0, 1000.0), "translational stiffness K per axis, N/m (K * l_max ~ the paper's ~10 N peak force)",
        POSITIVE)
    damping_ratio: float = setting(1.0, "zeta: D = 2 zeta sqrt(K m_eff) per axis", POSITIVE)
    effective_mass: float = setting(3.0, "Cartesian mass m_eff the damping is designed for, kg (the Panda's tip at "
                                    "the start pose: ~2.7-7 kg)", POSITIVE)
    rot_stiffness: float = setting(30.0, "rotational stiffness, N m/rad: holds the tool on its vertical start axis",
                                   POSITIVE)
    rot_damping: float = setting(2.0, "rotational damping, N m s/rad", POSITIVE)
    null_stiffness: float = setting(10.0, "null-space stiffness towards the start posture, N m/rad", NON_NEGATIVE)
    null_damping: float = setting(2.0, "null-space damping, N m s/rad", NON_NEGATIVE)

    def validate(self) -> None:
        if np.asarray(self.stiffness, dtype=float).shape != (3,):
            raise ValueError(f"controller.stiffness={list(np.ravel(self.stiffness))}: needs 3 values (N/m)")
        check_settings("controller", self)   # the ranges declared above (a direct construction, too)

    def damping(self, stiffness=None, ratio=None) -> np.ndarray:
        """D = 2 zeta sqrt(K m_eff) (parl.control.damping), by default of the configured K and zeta."""
        return damping(self.stiffness if stiffness is None else stiffness,
                       self.damping_ratio if ratio is None else ratio, self.effective_mass)


@numba.njit(cache=True, fastmath=False)
def impedance_kernel(jacp, jacr, qpos, qvel, p, R, x_d, xdot_d, R_d, K, D, kr, dr, kn, dn, q_null,
                     bias, tau_max, tau_out, vel_out):
    """Writes clipped joint torques into tau_out and the site twist (v, omega) into vel_out.

    Returns True when any torque had to be clipped.
    """
    nj = tau_out.shape[0]
    jac = np.empty((6, nj))
    for j in range(nj):
        for r in range(3):
            jac[r, j] = jacp[r, j]
            jac[3 + r, j] = jacr[r, j]
    for r in range(6):
        s = 0.0
        for j in range(nj):
            s += jac[r, j] * qvel[j]
        vel_out[r] = s
    w = np.empty(6)
    for r in range(3):
        w[r] = K[r] * (x_d[r] - p[r]) + D[r] * (xdot_d[r] - vel_out[r])
    # e_R = 0.5 * sum_i r_i x rd_i (columns of R and R_d): exact direction, small-angle magnitude.
    e0 = 0.0
    e1 = 0.0
    e2 = 0.0
    for i in range(3):
        a0, a1, a2 = R[0, i], R[1, i], R[2, i]
        b0, b1, b2 = R_d[0, i], R_d[1, i], R_d[2, i]
        e0 += a1 * b2 - a2 * b1
        e1 += a2 * b0 - a0 * b2
        e2 += a0 * b1 - a1 * b0
    w[3] = kr * 0.5 * e0 - dr * vel_out[3]
    w[4] = kr * 0.5 * e1 - dr * vel_out[4]
    w[5] = kr * 0.5 * e2 - dr * vel_out[5]
    # Null-space posture torque y projected by (I - J^T (J J^T)^-1 J): Cholesky of the 6x6 J J^T.
    y = np.empty(nj)
    for j in range(nj):
        y[j] = kn * (q_null[j] - qpos[j]) - dn * qvel[j]
    A = np.empty((6, 6))
    for r in range(6):
        for c in range(r + 1):
            s = 0.0
            for j in range(nj):
                s += jac[r, j] * jac[c, j]
            A[r, c] = s
    b = np.empty(6)
    for r in range(6):
        s = 0.0
        for j in range(nj):
            s += jac[r, j] * y[j]
        b[r] = s
    L = np.zeros((6, 6))
    for r in range(6):
        for c in range(r + 1):
            s = A[r, c]
            for k in range(c):
                s -= L[r, k] * L[c, k]
            if r == c:
                L[r, r] = np.sqrt(max(s, 1e-12))
            else:
                L[r, c] = s / L[c, c]
    z = np.empty(6)
    for r in range(6):
        s = b[r]
        for k in range(r):
            s -= L[r, k] * z[k]
        z[r] = s / L[r, r]
    for r in range(5, -1, -1):
        s = z[r]
        for k in range(r + 1, 6):
            s -= L[k, r] * z[k]
        z[r] = s / L[r, r]
    saturated = False
    for j in range(nj):
        t = bias[j] + y[j]
        for r in range(6):
            t += jac[r, j] * (w[r] - z[r])
        lim = tau_max[j]
        if t > lim:
            t = lim
            saturated = True
        elif t < -lim:
            t = -lim
            saturated = True
        tau_out[j] = t
    return saturated


class CartesianImpedance:
    """Tracks (x_d, xdot_d) at a MuJoCo site. Call `apply()` once per physics step, between
    mj_step1 (kinematics and bias forces of the current state) and mj_step2."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, site_id: int, gains: ImpedanceGains,
                 torque_limits: np.ndarray, q_null: np.ndarray):
        gains.validate()
        self.m, self.d, self.site = model, data, site_id
        self.gains = gains
        self.tau_max = np.asarray(torque_limits, dtype=float).copy()
        self.q_null = np.asarray(q_null, dtype=float).copy()
        # K and D: the arrays the compiled loop reads; an interface's law sets them through
        # `translational` (its LawContext.gains), SimRobot's commands through set_translational_gains.
        self.translational = TranslationalGains(gains.stiffness, gains.damping_ratio, gains.effective_mass)
        self.K = self.translational.K
        self.D = self.translational.D
        self.x_d = np.zeros(3)
        self.xdot_d = np.zeros(3)
        self.R_d = np.eye(3)
        nv = model.nv
        self._jacp = np.zeros((3, nv))
        self._jacr = np.zeros((3, nv))
        self.tau = np.zeros(NJ)
        self.twist = np.zeros(6)   # site linear and angular velocity of the last apply()
        self.saturated = False

    def set_target(self, x_d: np.ndarray, xdot_d: np.ndarray) -> None:
        self.x_d[:] = x_d
        self.xdot_d[:] = xdot_d

    def set_orientation(self, R_d: np.ndarray) -> None:
        self.R_d[:] = R_d

    def set_translational_gains(self, stiffness: np.ndarray, damping: np.ndarray) -> None:
        """K (N/m) and D (N s/m) as commanded (parl.deploy.sim_robot): both positive, per axis."""
        self.K[:] = stiffness
        self.D[:] = damping

    def reset_gains(self) -> None:
        self.translational.reset()

    def apply(self) -> np.ndarray:
        m, d, g = self.m, self.d, self.gains
        mujoco.mj_jacSite(m, d, self._jacp, self._jacr, self.site)
        self.saturated = impedance_kernel(
            self._jacp, self._jacr, d.qpos, d.qvel, d.site_xpos[self.site], d.site_xmat[self.site].reshape(3, 3),
            self.x_d, self.xdot_d, self.R_d, self.K, self.D, g.rot_stiffness, g.rot_damping,
            g.null_stiffness, g.null_damping, self.q_null, d.qfrc_bias, self.tau_max, self.tau, self.twist)
        d.ctrl[:NJ] = self.tau
        return self.tau
