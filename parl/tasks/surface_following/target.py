"""Surface following's moving target from the robot's own state, for the env and the robot alike.

The target the interfaces see (goal_hat) leads the tip along the estimated path: the path start
(press_depth below the estimated surface) until the first contact, then min(s_hat + lookahead,
path_length) along the path, press_depth below it, where s_hat is the farthest point of the
estimated path the tip has reached in contact (normal force >= contact_force, the tip at most
contact_zone above the estimated surface) within track_tol of it. Everything it reads a robot measures (the tip, the F/T reading along the tool axis) or is
given (the path estimate), so the runtime (parl.deploy.runtime) computes it as training did.

In training the task's compiled kernel computes it at every 1 ms tick (the task's kernel.py,
under task.target_from = "estimate"); PathTarget is the same rule in numpy, ticked by the
runtime at its command period. Task frame: the path runs along +x, the estimated surface's
normal is +z (the env's estimate assumes the nominal flat plate). Lengths in nanometres for the
progress, as the kernel keeps it, so the two agree to the nanometre.

Numpy only: the robot runtime imports this module without MuJoCo, numba or torch.
"""
from __future__ import annotations

import math

import numpy as np

from parl.config_fields import legacy_of
from parl.tasks.base import register_observer
from parl.tasks.peg_in_hole.rules import PegInHoleObserver
from parl.tasks.surface_following.rules import SurfaceFollowingConfig

NM = 1e9                      # progress is kept in integer nanometres (kernel and runtime)
PATH_DIRECTION = np.array([1.0, 0.0, 0.0])
SURFACE_NORMAL = np.array([0.0, 0.0, 1.0])
# the task parameters the target needs, with the range each must lie in (policy.json is data)
TARGET_PARAMETERS = {"path_length": (0.01, 0.15), "lookahead": (0.001, 0.05), "press_depth": (0.0, 0.03),
                     "track_tol": (1e-4, 0.02), "contact_force": (0.01, 10.0), "contact_zone": (0.001, 1.0)}
# what a policy.json from before a parameter existed trained with: the task config's legacy values
LEGACY_PARAMETERS = {k: v for k, v in legacy_of(SurfaceFollowingConfig).items() if k in TARGET_PARAMETERS}


def _parameter(params: dict, key: str) -> float:
    lo, hi = TARGET_PARAMETERS[key]
    v = params.get(key, LEGACY_PARAMETERS.get(key))
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and lo <= v <= hi):
        raise ValueError(f"policy.json task.{key}={v!r}: allowed: a number in [{lo:g}, {hi:g}]")
    return float(v)


class PathTarget:
    """The moving target (module docstring): `start(goal_hat)` at an episode's start, with the
    first target; `update(tip_pos, normal_force)` at every tick, returning the target now."""

    def __init__(self, path_length: float, lookahead: float, press_depth: float, track_tol: float,
                 contact_force: float, contact_zone: float):
        self.length, self.lookahead, self.depth = path_length, lookahead, press_depth
        self.track_tol, self.contact_force, self.contact_zone = track_tol, contact_force, contact_zone
        self.start(np.zeros(3))

    def start(self, goal_hat) -> None:
        """A new episode whose first target is goal_hat (m, task frame): the estimated path start
        press_depth below the estimated surface."""
        self.path_start = np.asarray(goal_hat, dtype=np.float64) + self.depth * SURFACE_NORMAL
        self.progress_nm = 0
        self.touched = False
        self.goal = np.asarray(goal_hat, dtype=np.float64).copy()

    def update(self, tip_pos, normal_force: float) -> np.ndarray:
        """The target after a tick that ended with the tip at tip_pos (m) and the F/T reading's
        force along the tool axis normal_force (N; +: pressing)."""
        r = np.asarray(tip_pos, dtype=np.float64) - self.path_start
        contact = normal_force >= self.contact_force and float(r @ SURFACE_NORMAL) <= self.contact_zone
        self.touched |= bool(contact)
        if contact:
            s = min(max(float(r @ PATH_DIRECTION), 0.0), self.length)
            lateral = r - s * PATH_DIRECTION - float(r @ SURFACE_NORMAL) * SURFACE_NORMAL
            if float(lateral @ lateral) <= self.track_tol * self.track_tol:
                self.progress_nm = max(self.progress_nm, int(s * NM))
        along = min(self.progress_nm / NM + self.lookahead, self.length) if self.touched else 0.0
        self.goal = self.path_start + along * PATH_DIRECTION - self.depth * SURFACE_NORMAL
        return self.goal


class SurfaceFollowingObserver(PegInHoleObserver):
    """Surface following's robot-state observation: peg-in-hole's layout and builder (goal_rel to
    the moving target, wrench, tcp_vel) with the target a PathTarget moves from the robot state.
    Built from policy.json "task" (the task's parameters); a policy trained with target_from =
    "true_path" saw a target no robot could compute and is refused."""

    def __init__(self, params: dict | None = None):
        super().__init__(params)
        source = self.params.get("target_from", "true_path")
        if source != "estimate":
            raise ValueError(f"policy.json task.target_from={source!r}: the policy was trained on a target that "
                             "advanced along the true path, which no robot measures; allowed: 'estimate' "
                             "(retrain with env.task.target_from=estimate, the default since it existed)")
        self.path = PathTarget(*(_parameter(self.params, k) for k in TARGET_PARAMETERS))

    def start(self, goal_hat) -> np.ndarray:
        self.path.start(goal_hat)
        return self.path.goal

    def target(self, tip_pos, wrench) -> np.ndarray:
        return self.path.update(tip_pos, float(wrench[2]))

    def workspace_origin(self, goal_hat: np.ndarray) -> np.ndarray:
        """The estimated centre of the plate's top face (the task frame's origin): the first
        target + path_length / 2 along the path and press_depth up."""
        p = self.path
        return np.asarray(goal_hat, dtype=np.float64) + p.length / 2 * PATH_DIRECTION + p.depth * SURFACE_NORMAL


register_observer("surface_following", SurfaceFollowingObserver)
