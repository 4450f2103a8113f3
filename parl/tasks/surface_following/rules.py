"""The surface-following task's configuration and reward (numpy only).

The path: a straight segment of path_length along the plate's x axis, centred on the plate's top
face. The plate moves per episode by U(-offset_range, offset_range) on x and y, by
U(-height_range, height_range) in height and tilts by U(-tilt_range, tilt_range) about its y axis
(so the surface rises or falls along the path); the policy's estimate of the path knows the x-y
offset up to a N(0, goal_estimate_std) error and nothing of the height or the tilt (it assumes
the nominal flat plate). The target the interfaces see (goal_hat) moves along the estimated path
as the tip progresses, press_depth below the estimated surface, so holding the force in the band
on an uncertain surface is left to the policy (parl.tasks.surface_following.kernel).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from parl.config_fields import NON_NEGATIVE, Range, check_settings, setting


@dataclass
class SurfaceFollowingConfig:
    """Lengths in metres, forces in newtons, angles in radians, times in seconds."""

    path_length: float = setting(
        0.08, "the straight path along the plate's x axis, centred on it, m", Range(0.01, 0.15))
    offset_range: float = setting(0.05, "plate (and path) offset U(-r, r) per horizontal axis, m", Range(0.0, 0.07))
    height_range: float = setting(0.003, "plate height offset U(-h, h), m: not in the estimate", Range(0.0, 0.01))
    tilt_range: float = setting(
        0.02, "plate tilt about its y axis U(-t, t), rad (0.02 rad = 1.15 deg)", Range(0.0, 0.05))
    goal_estimate_std: float = setting(0.001, "path estimate error on x, y, fixed per episode, m", Range(0.0, 0.01))
    goal_obs_noise_std: tuple[float, float, float] = setting(
        (0.0005, 0.0005, 0.0003), "per-observation noise of the goal distance, x, y, z, m", NON_NEGATIVE)
    force_noise_std: float = setting(0.2, "F/T observation noise per force axis, N (Table I's)", Range(0.0, 10.0))
    torque_noise_std: float = setting(0.02, "F/T observation noise per torque axis, N m", Range(0.0, 1.0))
    start_height: float = setting(0.02, "the tip starts this far above the nominal path start, m", Range(0.005, 0.1))
    press_depth: float = setting(
        0.008, "the target lies this far below the estimated surface, m (K * depth = 8 N)", Range(0.0, 0.03))
    lookahead: float = setting(0.01, "after first contact the target leads the progress by this, m", Range(0.001, 0.05))
    contact_force: float = setting(0.5, "normal force at or above which the tip is in contact, N ...", Range(0.01, 10.0))
    # The F/T reading along the tool axis also carries the probe's inertia: a fast interface that
    # stops hard in free space reads over contact_force with nothing touched (measured: VICES
    # decelerating at the workspace wall, 0.56-0.61 N 35 mm above the plate), which ended the
    # approach reward there. The true surface lies within height_range + the tilt's rise over the
    # plate (~4.5 mm) of the estimated one. Configs before the field ran without the zone (1 m).
    contact_zone: float = setting(
        0.01, "... with the tip at most this high above the estimated surface, m", Range(0.001, 1.0), legacy=1.0)
    force_low: float = setting(6.0, "the force band's lower edge, N", Range(0.0, 100.0))
    force_high: float = setting(12.0, "the force band's upper edge, N", Range(0.0, 200.0))
    force_abort: float = setting(30.0, "a normal force above this ends the episode (no success), N", Range(0.0, 500.0))
    track_tol: float = setting(
        0.004, "progress counts only within this lateral distance of the path, m", Range(1e-4, 0.02))
    end_tol: float = setting(
        0.003, "the path end is reached at progress >= path_length - end_tol, m", Range(1e-4, 0.02))
    band_fraction: float = setting(
        0.8, "success needs this fraction of the covered path in the band ...", Range(0.0, 1.0))
    success_hold: float = setting(0.25, "... then the band held at the end this long, s", Range(0.0, 60.0))
    timeout: float = setting(12.0, "an episode ends after this long, s", Range(0.1, 3600.0))
    workspace_margin: float = setting(
        0.02, "workspace X: the reachable paths' box + this on x, y, m ...", Range(0.001, 0.2))
    workspace_below: float = setting(
        0.04, "... from this below the lowest surface, m (K * 0.04 = 40 N > force_abort) ...", Range(0.001, 0.1))
    workspace_above_start: float = setting(0.03, "... to this above the start height, m", Range(0.0, 0.2))
    # Under "touch" a landing beside the path collects the whole approach reward and nothing then
    # shapes the slide onto it (measured: VICES lands 20-80 mm beside the path and stays off it).
    # PA-RL learns alike under both (its six runs on each); configs before the field ran "touch".
    approach_until: str = setting(
        "path", "the approach reward's potential (the tip's distance to the true target) runs until: path "
        "(the first progress along the path in contact) | touch (the first contact anywhere)",
        choices=("path", "touch"), legacy="touch")
    reward_scale: float = setting(
        10.0, "r = reward_scale (approach + (ds + ds_band) / L) + success_bonus 1[success]", Range(0.0, 1e4))
    success_bonus: float = setting(60.0, "the reward's bonus in a decision that ends in success", Range(0.0, 1e6))
    saturation_limit: float = setting(
        0.5, "continuous torque clipping this long counts as a simulation fault, s", Range(0.001, 3600.0))
    frozen_noise: bool = setting(False, "true: nominal flat plate, no estimate error, no noise")
    # what goal_hat's progress is measured on. "estimate": the estimated path, from the tip and the
    # F/T reading, which a robot measures (parl.tasks.surface_following.target); "true_path": the
    # true plate's path, which no robot knows (configs before the field ran so: their policies do
    # not export). The two differ by the estimate's error along the path (N(0, goal_estimate_std)).
    target_from: str = setting("estimate", "goal_hat advances with the progress along: estimate (the estimated "
                               "path, what a robot computes) | true_path (the true one; no robot can)",
                               choices=("estimate", "true_path"), legacy="true_path")

    def validate(self) -> None:
        check_settings("task", self)   # the ranges declared above (a direct construction, too)
        if len(self.goal_obs_noise_std) != 3 or min(self.goal_obs_noise_std) < 0:
            raise ValueError(f"task.goal_obs_noise_std={list(self.goal_obs_noise_std)}: needs 3 values >= 0")
        if not self.contact_force <= self.force_low < self.force_high < self.force_abort:
            raise ValueError(f"task.contact_force={self.contact_force} <= force_low={self.force_low} < "
                             f"force_high={self.force_high} < force_abort={self.force_abort} must hold")
        if self.end_tol >= self.path_length:
            raise ValueError(f"task.end_tol={self.end_tol} must be < task.path_length={self.path_length}")
        if self.success_hold >= self.timeout:
            raise ValueError(f"task.success_hold={self.success_hold} must be < task.timeout={self.timeout}")


def reward(approach_gain: float, progress_gain: float, band_gain: float, path_length: float, success: bool,
           c: SurfaceFollowingConfig) -> float:
    """r = reward_scale (approach_gain + (progress_gain + band_gain) / path_length) + success_bonus 1[success].

    Per decision: approach_gain (a potential difference, so it sums to at most 1 over the episode)
    is the decrease of the tip's distance to the true target in units of start_height, until the
    first contact (approach_until = touch) or the first progress on the path (path); progress_gain the path covered in contact this decision and band_gain the
    part of it covered with the normal force in the band (m). Staying put earns nothing, and a
    whole path in the band earns 2 reward_scale."""
    return c.reward_scale * (approach_gain + (progress_gain + band_gain) / path_length) + c.success_bonus * float(success)
