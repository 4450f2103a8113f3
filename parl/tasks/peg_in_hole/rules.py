"""The peg-in-hole task's rules, one definition each: its configuration, insertion and the hold
that makes it a success, the reward, and the robot-state part of the policy's observation.

Who uses what:
  TaskConfig                 PegInHoleTask (parl.tasks.peg_in_hole.task: scene, randomization,
                             termination), the configs (conf/task/peg_in_hole.yaml)
  is_inserted, hold_success  the task's compiled kernel (parl.tasks.peg_in_hole.kernel), which the
                             1 kHz loop calls at every tick, and PegInHoleSim.is_inserted
  reward                     PegInHoleTask.reward, once per decision
  ObsScale, STATE_OBSERVATIONS, PegInHoleObserver (write_state_observation / state_observation)
                             PegInHoleTask (the training env's observation), the export's
                             policy.json layout (parl.export) and the robot runtime
                             (parl.deploy.runtime, which finds the observer by the task's name)

Numpy only, plus numba where installed (parl.control.jit: the plain functions otherwise): the
deployment runtime imports this module without torch, MuJoCo or numba.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from parl.config_fields import NON_NEGATIVE, Range, check_settings, setting
from parl.control.jit import njit
from parl.tasks.base import ObsScale, StateObservation, StateObserver, register_observer  # noqa: F401 - ObsScale: re-exported


@dataclass
class TaskConfig:
    """Task geometry, randomization and termination. Lengths in metres, times in seconds."""

    hole_offset_range: float = setting(0.050, "Table I: hole offset U(-r, r) per horizontal axis, m", Range(0.0, 0.07))
    goal_estimate_std: float = setting(0.0015, "Table I: goal-estimate error N(0, std) on x, y, fixed per episode, m",
                                       Range(0.0, 0.02))
    goal_obs_noise_std: tuple[float, float, float] = setting(
        (0.0005, 0.0005, 0.0003), "Table I: per-observation noise of the goal distance, x, y, z, m", NON_NEGATIVE)
    force_noise_std: float = setting(0.2, "Table I: force reading noise per axis, N", Range(0.0, 10.0))
    torque_noise_std: float = setting(0.02, "Table I: torque reading noise per axis, N m", Range(0.0, 1.0))
    start_height: float = setting(0.030, "the peg tip starts this far above the block top, over the nominal hole "
                                  "centre, m", Range(0.005, 0.15))
    goal_depth: float = setting(0.020, "insertion goal p_g: the tip this far below the block top on the hole axis, m",
                                Range(0.0, 0.034))
    success_depth_tol: float = setting(0.003, "success: the tip within this depth of the goal, m", Range(1e-4, 0.02))
    success_lateral_tol: float = setting(0.0028, "success: the tip this close to the hole axis, m (radial clearance "
                                         "1.8 mm + 1 mm)", Range(1e-4, 0.02))
    success_hold: float = setting(2.0, "success: inserted continuously for this long, s (paper: 2 s)", Range(0.0, 60.0))
    timeout: float = setting(20.0, "an episode ends after this long, s (reading R7: real trials took 4.7-18.5 s)",
                             Range(0.1, 3600.0))
    workspace_margin_xy: float = setting(0.075, "workspace X: the nominal hole centre +- this in x, y, m",
                                         Range(0.001, 1.0))
    workspace_above_start: float = setting(0.030, "workspace X: from the goal depth up to this far above the start "
                                           "height, m", Range(0.0, 1.0))
    # a reward that is not finite (or negative) turns every episode into a simulation fault
    reward_scale: float = setting(10.0, "r = reward_scale (1 - tanh(reward_sharpness d)) + success_bonus 1[success]",
                                  Range(0.0, 1e4))
    reward_sharpness: float = setting(45.0, "the tanh's sharpness in the reward, 1/m", Range(0.0, 1e5))
    success_bonus: float = setting(60.0, "the reward's bonus in a decision that ends in success", Range(0.0, 1e6))
    saturation_limit: float = setting(0.5, "continuous torque clipping this long counts as a simulation fault, s",
                                      Range(0.001, 3600.0))
    frozen_noise: bool = setting(False, "true: no randomization, no noise (physics checks, scripted tests)")
    # The block's geometry (parl.tasks.peg_in_hole.scene; the paper's by default, a tight-clearance
    # family by config: conf/task/peg_in_hole_tight.yaml). The 20 mm peg is fixed.
    radial_clearance: float = setting(0.0018, "hole radius - peg radius, m (paper: a 23.6 mm hole, a 20 mm peg)",
                                      Range(5e-5, 0.005))
    chamfer: float = setting(0.0, "45-degree chamfer on the hole rim, width = depth, m (0: sharp)", Range(0.0, 0.003))
    hole_depth: float = setting(0.030, "blind hole depth, m (the block is 40 mm high)", Range(0.010, 0.036))

    def validate(self) -> None:
        check_settings("task", self)   # the ranges declared above (a direct construction, too)
        if len(self.goal_obs_noise_std) != 3 or min(self.goal_obs_noise_std) < 0:
            raise ValueError(f"task.goal_obs_noise_std={list(self.goal_obs_noise_std)}: needs 3 values >= 0")
        # 1e-9 m slack: 0.03 - 0.002 is 0.027999999999999997 in floats, and the documented
        # goal_depth=0.028 in a 0.03 hole must pass
        if self.goal_depth > self.hole_depth - 0.002 + 1e-9:
            raise ValueError(f"task.goal_depth={self.goal_depth}: allowed range [0, {self.hole_depth - 0.002:g}] "
                             f"(2 mm above the bottom of the task.hole_depth={self.hole_depth} hole)")
        if self.success_hold >= self.timeout:
            raise ValueError(f"task.success_hold={self.success_hold} must be < task.timeout={self.timeout}")


# -- success ------------------------------------------------------------------------------------
@njit(cache=True)
def is_inserted(p, goal, lateral_tol, depth_tol) -> bool:
    """The peg tip p is inserted: within lateral_tol of the hole axis through `goal` and within
    depth_tol of the goal depth. Squared lateral distance: no sqrt in the per-tick loop."""
    dx = p[0] - goal[0]
    dy = p[1] - goal[1]
    return dx * dx + dy * dy <= lateral_tol * lateral_tol and abs(p[2] - goal[2]) <= depth_tol


@njit(cache=True)
def hold_success(inserted, held, hold_ticks):
    """(consecutive inserted ticks after this tick, success): insertion counts only while it lasts,
    and the episode succeeds on an inserted tick once it has lasted hold_ticks
    (TaskConfig.success_hold in physics steps)."""
    if not inserted:
        return 0, False
    held += 1
    return held, held >= hold_ticks


# -- reward -------------------------------------------------------------------------------------
def reward(distance: float, success: bool, c: TaskConfig) -> float:
    """r = reward_scale (1 - tanh(reward_sharpness d)) + success_bonus 1[success], d the tip's
    distance to the goal (m), taken at the end of each decision (reading R4)."""
    return c.reward_scale * (1.0 - np.tanh(c.reward_sharpness * distance)) + c.success_bonus * float(success)


# -- the robot-state observation ----------------------------------------------------------------
# In this order at the start of the env's observation buffer; tcp_vel's scale is the reference's
# v_max (env.bounds.v_max), the others are ObsScale's.
STATE_OBSERVATIONS = (
    StateObservation("goal_rel", 3, "(goal_hat - tip_pos) / scale", "m"),
    StateObservation("wrench", 6, "[force / scale[0:3], torque / scale[3:6]] (tared F/T, sensor frame)", "N, N m"),
    StateObservation("tcp_vel", 3, "tip_vel / scale", "m/s"),
)
STATE_KEYS = tuple(e.key for e in STATE_OBSERVATIONS)
STATE_DIM = sum(e.dim for e in STATE_OBSERVATIONS)


def state_observation_scales(scale: ObsScale, v_scale: float) -> dict[str, float | list[float]]:
    """The divisor of each STATE_OBSERVATIONS entry (per axis where it differs)."""
    return {"goal_rel": scale.length, "wrench": [scale.force] * 3 + [scale.torque] * 3, "tcp_vel": v_scale}


def write_state_observation(out: np.ndarray, goal_rel, wrench, tip_vel, scale: ObsScale, v_scale: float) -> None:
    """out[0:STATE_DIM] = the scaled robot-state observation, in STATE_OBSERVATIONS order.

    goal_rel: estimated goal - peg tip (m; the env adds its observation noise first); wrench: the
    tared F/T reading (N, N m); tip_vel: m/s. The divisions run in float64 and round once on the
    store into `out` (float32 in the env and the runtime alike)."""
    out[0:3] = goal_rel / scale.length
    out[3:6] = wrench[:3] / scale.force
    out[6:9] = wrench[3:] / scale.torque
    out[9:12] = tip_vel / v_scale


class PegInHoleObserver(StateObserver):
    """Peg-in-hole's robot-state observation (STATE_OBSERVATIONS), the one builder of the env
    (PegInHoleTask) and the robot runtime (parl.deploy.runtime, by policy.json's task name)."""

    state_observations = STATE_OBSERVATIONS

    def scales(self, obs_scale: ObsScale, v_scale: float) -> dict[str, float | list[float]]:
        return state_observation_scales(obs_scale, v_scale)

    def write(self, out, goal_hat, tip_pos, tip_vel, wrench, obs_scale, v_scale, goal_noise=None) -> None:
        g = goal_hat - tip_pos
        if goal_noise is not None:
            g = g + goal_noise
        write_state_observation(out, g, wrench, tip_vel, obs_scale, v_scale)

    def workspace_origin(self, goal_hat: np.ndarray) -> np.ndarray | None:
        """The estimated hole top: goal_hat + goal_depth z (task.goal_depth, policy.json); None for
        parameters without goal_depth (a task that shares this observation but not the hole)."""
        if "goal_depth" not in self.params:
            return None
        d = self.params["goal_depth"]
        if isinstance(d, bool) or not isinstance(d, (int, float)) or not (np.isfinite(d) and d >= 0):
            raise ValueError(f"policy.json task.goal_depth={d!r}: allowed: a finite number >= 0 (m)")
        return np.asarray(goal_hat, dtype=np.float64) + np.array([0.0, 0.0, float(d)])


register_observer("peg_in_hole", PegInHoleObserver)


def state_observation(goal_rel, wrench, tip_vel, scale: ObsScale, v_scale: float) -> dict[str, np.ndarray]:
    """{key: float32 array} of the robot-state observation (views of one buffer)."""
    buf = np.empty(STATE_DIM, dtype=np.float32)
    write_state_observation(buf, goal_rel, wrench, tip_vel, scale, v_scale)
    return dict(zip(STATE_KEYS, np.split(buf, np.cumsum([e.dim for e in STATE_OBSERVATIONS])[:-1])))
