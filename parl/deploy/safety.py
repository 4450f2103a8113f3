"""The deployment's own safety bounds: given by the robot owner, never read from a policy.

    safety = load_safety("cell.json")            # or DeploymentSafety.from_dict({...})
    runtime = PolicyRuntime(artifact, goal_hat, safety=safety, ...)

A cell file is a JSON object with exactly these keys (SI units, task frame; parl.deploy.robot):

  v_max              m/s     largest ||xdot_d|| ever commanded
  l_max              m       largest lead ||x_d - p|| of the commanded equilibrium from the tip
  workspace_low      [3] m   the box every commanded x_d stays in (task frame, absolute:
  workspace_high     [3] m   the owner measures it in the cell, not relative to a goal estimate)
  k_max              [3] N/m   largest translational stiffness per axis (the policy's nominal
  d_max              [3] N s/m and any variable-impedance gain); likewise the damping
  max_tip_jump       m       largest tip displacement between two consecutive states: more is a
                             sensing fault (a 1 m jump in 10 ms is not motion)
  command_timeout    s       largest gap between two consecutive state timestamps (and, for a
                             robot adapter, the longest wait for a state): a later state stops

Every key above is required and must be finite and > 0 (workspace_low < workspace_high per axis):
a NaN or missing bound is an error, never "no bound". The policy's trained bounds (policy.json
reference, where `applies` names them, and its workspace box) may only tighten these:
`effective_limits` takes the smaller of each and the intersection of the boxes.

Plausibility bounds: what a state may report before the runtime believes it (`implausible`; a
state beyond any of them stops the episode, naming the field, before the policy sees it). Optional
in a cell file (finite and > 0 where given); the defaults are far beyond what the arm can do, so
only a sensing or transport fault reaches them:

  max_force          N       ||wrench[0:3]||, default 1000: the Franka arms' largest joint torque is
                             87 N m (joints 1-4), under 300 N at a tool 0.3 m or more from those
                             axes, and their payload is 3 kg
  max_torque         N m     ||wrench[3:6]||, default 100: above that largest joint torque
  max_tip_speed      m/s     ||tip_vel||, default 2.5: the arms' published Cartesian limits (1.7 m/s
                             translation, 2.5 rad/s rotation of the flange) keep a tip within 0.3 m
                             of the flange below 1.7 + 2.5 x 0.3 = 2.45 m/s; the cell's own v_max is
                             some cm/s

and, for an adapter that reports joint states (RobotState.q, dq), the robot model's limits: the
union of the Panda's and the FR3's published joint ranges (libfranka, "Robot and interface
specifications") widened by Q_MARGIN, and 1.5 x their largest joint speeds (a Franka stops itself
at its limit). The robot clock's advance per tick is checked by the runtime against the robot's
own period (PolicyRuntime.check_state).
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from parl.deploy.robot import SafetyLimits

_SCALARS = ("v_max", "l_max", "max_tip_jump", "command_timeout")
_VECTORS = ("workspace_low", "workspace_high", "k_max", "d_max")
REQUIRED = _SCALARS + _VECTORS
# Plausibility bounds (module docstring): optional keys, these defaults where a cell file omits them.
PLAUSIBILITY_DEFAULTS = {"max_force": 1000.0, "max_torque": 100.0, "max_tip_speed": 2.5}
FIELDS = REQUIRED + tuple(PLAUSIBILITY_DEFAULTS)

# The Franka arms' published joint limits (libfranka's "Robot and interface specifications", Panda
# and FR3), as their union: a reading outside it (by more than Q_MARGIN, sensing noise) is no pose
# either arm can take; joint speeds beyond DQ_FACTOR x the larger published limit likewise.
FRANKA_Q_LOW = np.array([-2.8973, -1.7837, -2.9007, -3.0718, -2.8973, -0.0175, -3.0159])
FRANKA_Q_HIGH = np.array([2.8973, 1.7837, 2.9007, -0.0698, 2.8973, 4.5169, 3.0159])
FRANKA_DQ_MAX = np.array([2.62, 2.62, 2.62, 2.62, 5.26, 4.18, 5.26])
Q_MARGIN = 0.1      # rad
DQ_FACTOR = 1.5


@dataclass(frozen=True)
class DeploymentSafety:
    """The robot owner's bounds (see the module docstring for units and meaning)."""

    v_max: float
    l_max: float
    workspace_low: np.ndarray
    workspace_high: np.ndarray
    k_max: np.ndarray
    d_max: np.ndarray
    max_tip_jump: float
    command_timeout: float
    max_force: float = PLAUSIBILITY_DEFAULTS["max_force"]
    max_torque: float = PLAUSIBILITY_DEFAULTS["max_torque"]
    max_tip_speed: float = PLAUSIBILITY_DEFAULTS["max_tip_speed"]

    @classmethod
    def from_dict(cls, d, source: str = "safety") -> "DeploymentSafety":
        """Validated; ValueError naming `source`, the key, its value and the allowed range."""
        if not isinstance(d, dict):
            raise ValueError(f"{source}: a JSON object with keys {list(FIELDS)}, got {type(d).__name__}")
        unknown = sorted(set(d) - set(FIELDS))
        missing = [k for k in REQUIRED if k not in d]
        if unknown or missing:
            raise ValueError(f"{source}: " + "; ".join(
                ([f"unknown keys {unknown}"] if unknown else []) + ([f"missing keys {missing}"] if missing else []))
                + f"; allowed: exactly {list(REQUIRED)}, optionally {list(PLAUSIBILITY_DEFAULTS)}")
        out = {}
        for k in _SCALARS + tuple(k for k in PLAUSIBILITY_DEFAULTS if k in d):
            v = d[k]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
                raise ValueError(f"{source}.{k}={v!r}: allowed: a finite number > 0")
            out[k] = float(v)
        for k in _VECTORS:
            v = d[k]
            ok = (isinstance(v, (list, tuple, np.ndarray)) and len(v) == 3
                  and all(not isinstance(x, bool) and isinstance(x, (int, float, np.floating)) for x in v))
            a = np.array(v, dtype=np.float64) if ok else None
            if a is None or not np.all(np.isfinite(a)) or (k in ("k_max", "d_max") and not np.all(a > 0)):
                rng = "3 finite numbers > 0" if k in ("k_max", "d_max") else "3 finite numbers (m)"
                raise ValueError(f"{source}.{k}={v!r}: allowed: {rng}")
            out[k] = a
        if not np.all(out["workspace_low"] < out["workspace_high"]):
            raise ValueError(f"{source}: workspace_low={out['workspace_low'].tolist()} must be < "
                             f"workspace_high={out['workspace_high'].tolist()} on every axis")
        return cls(**out)

    def to_dict(self) -> dict:
        return {k: (getattr(self, k).tolist() if k in _VECTORS else getattr(self, k)) for k in FIELDS}


def implausible(state, safety: DeploymentSafety) -> str | None:
    """The first field of a (validated) RobotState beyond the plausibility bounds (module
    docstring), as one line naming it, its value and the bound; None for a plausible state."""
    w = np.asarray(state.wrench, dtype=np.float64)
    # math.hypot: no overflow to inf for a 1e300 reading, so the message carries its value
    for field, value, bound, unit in (
            ("wrench force ||f||", math.hypot(*w[:3]), ("max_force", safety.max_force), "N"),
            ("wrench torque ||tau||", math.hypot(*w[3:]), ("max_torque", safety.max_torque), "N m"),
            ("tip_vel ||v||", math.hypot(*np.asarray(state.tip_vel, dtype=np.float64)),
             ("max_tip_speed", safety.max_tip_speed), "m/s")):
        if value > bound[1]:
            return f"RobotState.{field} = {value:.6g} {unit} > {bound[0]} {bound[1]:g} {unit}"
    if state.q is not None:
        q = np.asarray(state.q, dtype=np.float64)
        out = np.flatnonzero((q < FRANKA_Q_LOW - Q_MARGIN) | (q > FRANKA_Q_HIGH + Q_MARGIN))
        if out.size:
            j = int(out[0])
            return (f"RobotState.q[{j}] = {q[j]:.6g} rad outside the arm's joint range [{FRANKA_Q_LOW[j]}, "
                    f"{FRANKA_Q_HIGH[j]}] +- {Q_MARGIN} rad")
    if state.dq is not None:
        dq = np.abs(np.asarray(state.dq, dtype=np.float64))
        out = np.flatnonzero(dq > DQ_FACTOR * FRANKA_DQ_MAX)
        if out.size:
            j = int(out[0])
            return (f"RobotState.dq[{j}] = {state.dq[j]:.6g} rad/s beyond {DQ_FACTOR} x the arm's joint speed "
                    f"limit {FRANKA_DQ_MAX[j]} rad/s")
    return None


def load_safety(path) -> DeploymentSafety:
    """The owner's cell file (JSON, module docstring); ValueError naming the file and key."""
    path = Path(path)
    try:
        d = json.loads(path.read_text())
    except FileNotFoundError:
        raise ValueError(f"{path}: safety config not found") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ValueError(f"{path}: not JSON ({e})") from None
    return DeploymentSafety.from_dict(d, source=str(path))


def effective_limits(owner: DeploymentSafety, policy_v_max: float, policy_l_max: float,
                     policy_ws_low: np.ndarray, policy_ws_high: np.ndarray) -> SafetyLimits:
    """The owner's bounds tightened by the policy's (inf: a bound the policy was not trained
    with); ValueError when the two workspace boxes do not overlap."""
    low = np.maximum(owner.workspace_low, policy_ws_low)
    high = np.minimum(owner.workspace_high, policy_ws_high)
    if not np.all(low < high):
        raise ValueError(f"the policy's workspace [{policy_ws_low.tolist()}, {policy_ws_high.tolist()}] (placed at "
                         f"the workspace origin) does not overlap the cell's [{owner.workspace_low.tolist()}, "
                         f"{owner.workspace_high.tolist()}]")
    return SafetyLimits(min(owner.v_max, policy_v_max), min(owner.l_max, policy_l_max), low, high,
                        k_max=owner.k_max.copy(), d_max=owner.d_max.copy())


# Reference speed and lead limits by name, (v_max m/s, l_max m): "simulation", parl's simulated
# cell's (simulation_cell), wide enough for every interface's trained motion, so the policy's own
# bounds bind there as in training; "cell", a cautious first real cell's (the franky-sim cell's).
SPEED_LIMITS = {"simulation": (0.25, 0.05), "cell": (0.05, 0.015)}


def speed_limits(name: str) -> tuple[float, float]:
    """(v_max, l_max) of SPEED_LIMITS[name]; ValueError naming the allowed names."""
    if name not in SPEED_LIMITS:
        raise ValueError(f"limits={name!r}: allowed: {', '.join(SPEED_LIMITS)}")
    return SPEED_LIMITS[name]


def with_speed_limits(safety: DeploymentSafety, name: str) -> DeploymentSafety:
    """`safety` with the speed and lead limits `name` (SPEED_LIMITS), all else kept."""
    v_max, l_max = speed_limits(name)
    return replace(safety, v_max=v_max, l_max=l_max)


def simulation_cell(ws_low, ws_high) -> DeploymentSafety:
    """The owner's bounds of parl's simulated cell (SimRobot), for a workspace box in its world
    frame: wide enough for every interface's trained motion (VICES / TCP-Pose move up to 2 mm per
    component per 16 ms decision, 0.22 m/s; VICES stiffness up to 900 N/m), so in simulation the
    policy's own bounds are the ones that bind, as in training."""
    v_max, l_max = speed_limits("simulation")
    return DeploymentSafety(v_max=v_max, l_max=l_max, workspace_low=np.asarray(ws_low, float).copy(),
                            workspace_high=np.asarray(ws_high, float).copy(), k_max=np.full(3, 2000.0),
                            d_max=np.full(3, 500.0), max_tip_jump=0.01, command_timeout=0.05)
