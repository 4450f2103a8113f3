"""Bounded reference generator (paper Sec. "Motion Planning and Control").

    xdot_d      = sat_{v_max}(xdot_desired)            (eq. bounded_reference_velocity,
                                                         xdot_desired = g_v F_APF(p_c))
    x_d <- x_d + dt * xdot_d                            (eq. target_integration)
    x_d in X,  ||x_d - p_c|| <= l_max                   (eq. target_constraints)

The velocity reported with the target (``xdot_d`` of ``step``, fed to the impedance damping term)
is the target's actual motion saturated at v_max, sat_{v_max}((x_d_new - x_d_old) / dt): equal to
the saturated desired velocity above while no constraint is active.

Units: positions in metres, velocities in m/s, dt in seconds. X is an axis-aligned box.

Which bounds apply is per interface (reading R3, docs/design.md): PA-RL's reference (the APF
module, paper Sec. "Motion Planning and Control") has all three; TCP-Vel has its own
||v|| <= 0.03 m/s and X; TCP-Pose/VICES only X (their +-2 mm per decision is the action box).
A bound that does not apply is passed as None (it then acts as +inf).

Integration rate (reading R11, `env.bounds.integration`): with dt = the reference period the
target jumps once per update ("update"); with dt = the 1 ms physics step and the latest desired
velocity held between updates, the same step runs at every control tick ("tick", the default:
x_d moves by at most dt * v_max per tick while the lead bound is inactive). The simulator's
compiled tick loop (parl.sim.native_loop) calls the same kernel `_bounded_step`.

The constraints are enforced as "clamp to the lead ball around p_c, then project onto X".
Box projection is non-expansive and leaves p_c fixed when p_c is in X, so both constraints hold
after the projection whenever the measured position p_c lies inside X. If p_c is outside X the
two sets may not intersect; the workspace then takes precedence (x_d stays in X, the lead bound
may be exceeded), because X is the hard safety limit of the commanded equilibrium.

numpy and one kernel compiled by numba where it is installed (parl.control.jit), no torch: the
same code runs in simulation and on a real-robot runtime.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from parl.config_fields import POSITIVE, check_settings, setting
from parl.control.jit import njit

__all__ = ["sat_norm", "project_box", "clamp_lead", "BoundedReference"]


def sat_norm(v: np.ndarray, vmax: float) -> np.ndarray:
    """Scale ``v`` down to Euclidean norm ``vmax`` if it is longer; direction is preserved."""
    if not vmax >= 0.0:
        raise ValueError(f"vmax: {vmax}; allowed: >= 0")
    v = np.asarray(v, dtype=np.float64)
    # hypot is overflow-safe: sqrt(v @ v) would give inf (and a zero result) for |v_i| ~ 1e300.
    n = math.hypot(*v.reshape(-1))
    if n > vmax:
        return v * (vmax / n)
    return v.copy()


def project_box(x: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Euclidean projection of ``x`` onto the box [low, high] (componentwise clip)."""
    return np.minimum(np.maximum(np.asarray(x, dtype=np.float64), low), high)


def clamp_lead(x_d: np.ndarray, p_c: np.ndarray, l_max: float) -> np.ndarray:
    """Projection of ``x_d`` onto the closed ball of radius ``l_max`` around ``p_c``."""
    if not l_max >= 0.0:
        raise ValueError(f"l_max: {l_max}; allowed: >= 0")
    x_d = np.asarray(x_d, dtype=np.float64)
    d = x_d - p_c
    n = math.hypot(*d)
    if n > l_max:
        return p_c + d * (l_max / n)
    return x_d.copy()


def _vec3(name: str, value) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (3,):
        raise ValueError(f"{name}: shape {arr.shape}; allowed: (3,)")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: non-finite value {arr.tolist()}; allowed: finite")
    return arr


def _positive(name: str, value, unit: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: {value!r}; allowed: finite number > 0 {unit}") from None
    if not (math.isfinite(v) and v > 0.0):
        raise ValueError(f"{name}: {value!r} {unit}; allowed: finite > 0")
    return v


INTEGRATION_MODES = ("tick", "update")


@dataclass
class ReferenceBounds:
    """The config of a BoundedReference (env.bounds): the bounds (reading R3) and how the target
    is integrated (reading R11). Which of v_max / l_max applies is the interface's
    (`action.reference_bounds`); X always."""

    v_max: float = setting(0.03, "m/s, velocity bound: PA-RL's reference and TCP-Vel's ||v|| (the paper's TCP-Vel "
                           "bound)", POSITIVE)
    l_max: float = setting(0.010, "m, lead distance of PA-RL's reference: K * l_max = 10 N, about the paper's peak "
                           "force", POSITIVE)
    integration: str = setting("tick", "tick: x_d += dt xdot_d at every 1 ms tick from the latest reference velocity "
                               "(constraints every tick); update: x_d jumps once per reference update",
                               choices=INTEGRATION_MODES)

    def validate(self) -> None:
        check_settings("bounds", self)   # the ranges and choices declared above (a direct construction, too)


class BoundedReference:
    """Stateful bounded reference x_d for the equilibrium of a Cartesian impedance controller.

    v_max: velocity-norm bound [m/s] or None (not applied); l_max: lead bound ||x_d - p_c|| [m]
    or None (not applied); ws_low/ws_high: workspace box X [m] (always applied); dt: integration
    step [s] (0.01 for one jump per 100 Hz update, 0.001 for integration at the control ticks).

    Attributes after ``reset``/``step``: ``x_d`` (m), ``xdot_eff`` ((x_d_new - x_d_old) / dt, m/s:
    the target's actual motion over the step) and ``xdot_d`` (sat_vmax(xdot_eff), m/s: the velocity
    handed to the impedance law with x_d). xdot_d equals sat_vmax(xdot_desired) only while no
    constraint is active; it is 0 while a workspace face holds the target, and follows p_c while
    the lead ball drags the target along (then it may be below |xdot_eff|). The three are
    fixed arrays updated in place (the compiled tick loop writes into them); ``step`` and
    ``reset`` return copies.
    """

    def __init__(self, v_max: float | None, l_max: float | None, ws_low, ws_high, dt: float) -> None:
        self.v_max = math.inf if v_max is None else _positive("v_max", v_max, "m/s")
        self.l_max = math.inf if l_max is None else _positive("l_max", l_max, "m")
        self.dt = _positive("dt", dt, "s")
        self.ws_low = _vec3("ws_low", ws_low)
        self.ws_high = _vec3("ws_high", ws_high)
        if np.any(self.ws_low >= self.ws_high):
            raise ValueError(f"ws_low/ws_high: {self.ws_low.tolist()} / {self.ws_high.tolist()} m; "
                             "allowed: ws_low < ws_high on every axis")
        self.x_d = np.zeros(3)
        self.xdot_d = np.zeros(3)
        self.xdot_eff = np.zeros(3)
        self._x_new = np.zeros(3)
        self._ready = False

    @property
    def applies(self) -> tuple[str, ...]:
        """The bounds this reference enforces besides the workspace: a subset of (v_max, l_max)."""
        return tuple(n for n in ("v_max", "l_max") if math.isfinite(getattr(self, n)))

    def reset(self, x_d0, p_c=None) -> np.ndarray:
        """Start the reference at ``x_d0`` [m], projected into X (and first clamped to the lead ball
        around ``p_c`` if given). Velocities restart at zero. Returns a copy of x_d."""
        x = _vec3("x_d0", x_d0)
        if p_c is not None:
            x = clamp_lead(x, _vec3("p_c", p_c), self.l_max)
        self.x_d[:] = project_box(x, self.ws_low, self.ws_high)
        self.xdot_d[:] = 0.0
        self.xdot_eff[:] = 0.0
        self._ready = True
        return self.x_d.copy()

    def step(self, xdot_desired, p_c) -> tuple[np.ndarray, np.ndarray]:
        """Advance one period: returns copies of (x_d [m], xdot_d [m/s]).

        xdot_d is the target's actual motion over the period, saturated at v_max; it equals
        sat(xdot_desired) whenever no constraint is active.

        xdot_desired: unsaturated velocity [m/s], e.g. g_v * F_APF(p_c); p_c: measured position [m].
        """
        if not self._ready:
            raise RuntimeError("BoundedReference.step called before reset(x_d0)")
        v = np.asarray(xdot_desired, dtype=np.float64)
        p = np.asarray(p_c, dtype=np.float64)
        if v.shape != (3,):
            _vec3("xdot_desired", v)
        if p.shape != (3,):
            _vec3("p_c", p)
        bad = _bounded_step(self.x_d, v, p, self.v_max, self.l_max, self.ws_low, self.ws_high, self.dt,
                            self._x_new, self.xdot_d, self.xdot_eff)
        if bad:
            _vec3("xdot_desired" if bad == 1 else "p_c", v if bad == 1 else p)   # raises, naming the input
        self.x_d[:] = self._x_new
        return self.x_d.copy(), self.xdot_d.copy()


@njit(cache=True)
def _norm3(a, b, c):
    # Scaled like math.hypot: no overflow for components ~1e300 (sqrt of the squares would be inf).
    m = max(abs(a), abs(b), abs(c))
    if m == 0.0:
        return 0.0
    a, b, c = a / m, b / m, c / m
    return m * math.sqrt(a * a + b * b + c * c)


@njit(cache=True)
def _bounded_step(x_d, v, p, v_max, l_max, low, high, dt, x_new, xdot_d, xdot_eff):
    """One period of the reference (the docstring of BoundedReference.step), compiled: it runs at
    100 Hz in every PA-RL decision, or at every 1 kHz tick inside parl.sim.native_loop. v_max /
    l_max may be +inf (bound not applied). x_new must not alias x_d. Returns 1 / 2 if
    xdot_desired / p_c is not finite (nothing written), else 0."""
    for k in range(3):
        if not math.isfinite(v[k]):
            return 1
        if not math.isfinite(p[k]):
            return 2
    n = _norm3(v[0], v[1], v[2])
    s = v_max / n if n > v_max else 1.0                       # sat_norm(v, v_max)
    for k in range(3):
        x_new[k] = x_d[k] + dt * (v[k] * s)
    d0, d1, d2 = x_new[0] - p[0], x_new[1] - p[1], x_new[2] - p[2]
    n = _norm3(d0, d1, d2)
    if n > l_max:                                             # clamp_lead(x_new, p, l_max)
        x_new[0], x_new[1], x_new[2] = p[0] + d0 * (l_max / n), p[1] + d1 * (l_max / n), p[2] + d2 * (l_max / n)
    for k in range(3):                                        # project_box(., low, high)
        x_new[k] = min(max(x_new[k], low[k]), high[k])
        xdot_eff[k] = (x_new[k] - x_d[k]) / dt
    n = _norm3(xdot_eff[0], xdot_eff[1], xdot_eff[2])
    s = v_max / n if n > v_max else 1.0                       # sat_norm(xdot_eff, v_max)
    for k in range(3):
        xdot_d[k] = xdot_eff[k] * s
    return 0
