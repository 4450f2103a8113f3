"""The damping rule of the Cartesian impedance law, defined once: D = 2 zeta sqrt(K m_eff) per
axis (critical damping at zeta = 1 for the effective Cartesian mass m_eff). The simulator's gains
(parl.sim.impedance.ImpedanceGains) and the robot runtime's (parl.deploy.runtime) both call it,
so a variable-impedance law commands the same D on either side. Numpy only."""
from __future__ import annotations

import numpy as np


def damping(stiffness, ratio, effective_mass: float) -> np.ndarray:
    """D (N s/m) per axis for stiffness K (N/m, per axis), damping ratio zeta (scalar or per axis)
    and effective mass m_eff (kg)."""
    k = np.asarray(stiffness, dtype=float)
    return 2.0 * np.asarray(ratio, dtype=float) * np.sqrt(k * effective_mass)
