"""The translational impedance gains an action interface may set (VICES), numpy only.

The impedance force is F = K (x_d - p) + D (xdot_d - v) per axis; a damping ratio zeta names D
through the controller's effective Cartesian mass, D = 2 zeta sqrt(K m_eff). The simulation's
controller (parl.sim.impedance) and the deployment runtime (parl.deploy.runtime) both hold one
TranslationalGains: in the simulation its K and D arrays are the ones the compiled physics loop
reads, on the robot they are what the runtime commands.
"""
from __future__ import annotations

import numpy as np

from parl.control.damping import damping   # the one damping rule (re-exported here)


class TranslationalGains:
    """K and D (3,) now applied, the configured (nominal) values they reset to, and the setter
    a variable-impedance law uses. K and D are written in place: holders of the arrays see the
    change."""

    def __init__(self, stiffness, damping_ratio: float, effective_mass: float):
        self.nominal_stiffness = np.asarray(stiffness, dtype=float).copy()
        self.nominal_ratio = float(damping_ratio)
        self.effective_mass = float(effective_mass)
        self.K = self.nominal_stiffness.copy()
        self.D = damping(self.nominal_stiffness, self.nominal_ratio, self.effective_mass)

    def damping(self, stiffness, ratio) -> np.ndarray:
        return damping(stiffness, ratio, self.effective_mass)

    def set(self, stiffness, damping_ratio) -> None:
        """Stiffness K (N/m) and damping ratio zeta per axis (both > 0; the interface's bounds)."""
        self.K[:] = stiffness
        self.D[:] = damping(stiffness, damping_ratio, self.effective_mass)

    def reset(self) -> None:
        """Back to the configured gains."""
        self.K[:] = self.nominal_stiffness
        self.D[:] = damping(self.nominal_stiffness, self.nominal_ratio, self.effective_mass)
