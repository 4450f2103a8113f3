"""The surface-following rule the 1 kHz loop calls at every tick (parl.sim.native_loop.TASK_KERNEL).

Normal force f_n: the tared F/T force along the tool axis (the sensor's z; +f_z is the push along
the tool, parl.sim.ft_sensor). The controller holds the tool vertical, and the plate's normal
stays within tilt_range (<= 0.05 rad) of it: the force along the plate normal differs from f_n by
at most 1 - cos(0.05) = 0.13 % plus the friction's share mu sin(0.05) = 1.5 % (mu = 0.3).

At every tick:
  * f_n > force_abort ends the episode (KERNEL_END).
  * A tick is in contact with f_n >= contact_force and the tip at most contact_zone above the
    estimated surface (the F/T reading also carries the probe's inertia, which reads over
    contact_force in free space); the first such tick is the first contact.
  * Progress s (the tip projected on the true path, clamped to [0, L]) only grows, and only on a
    tick in contact within track_tol of the path laterally; what it grows by on a tick with f_n in
    [force_low, force_high] also counts as covered in the band.
  * The target: before first contact the path start, afterwards min(s + lookahead, L) along the
    path, press_depth below the surface: on the true plate (goal, what the reward measures) and
    on the estimated one (goal_hat, what the interfaces see). Both are written in place here, so
    a law reading goal_hat at its next reference update follows the path.
  * goal_hat's progress (FROM_ESTIMATE, task.target_from = "estimate"): s_hat, measured as s is
    but on the estimated path (the tip projected on it, within track_tol of it), at every tick,
    arrived or not: what a robot can compute from its own state (parl.tasks.surface_following.
    target.PathTarget, the same rule in numpy for the robot runtime). target_from = "true_path"
    (configs before the field): goal_hat advances with the true path's s, as goal does.
  * At s >= L - end_tol: with the band covering band_fraction of s, the tip has arrived (else
    KERNEL_END); then f_n in the band for success_hold ticks in a row is a success.
"""
from __future__ import annotations

import numpy as np
from numba import cfunc, njit

from parl.sim.native_loop import KERNEL_END, KERNEL_RUN, KERNEL_SUCCESS, TASK_KERNEL
from parl.tasks.surface_following.target import NM

# params (float64): the two targets (written by the kernel), the true and the estimated path
# (start, unit direction, surface normal, world frame), then the scalars.
GOAL, GOAL_HAT = 0, 3
P0, U, N, P0_HAT, U_HAT, N_HAT = 6, 9, 12, 15, 18, 21
LENGTH, LOOKAHEAD, DEPTH, TRACK_TOL, CONTACT, LOW, HIGH, ABORT, END_TOL, FRACTION, HOLD, FROM_ESTIMATE, ZONE = \
    range(24, 37)
N_PARAMS = 37
# state (int64; the sim zeroes it at every reset): lengths in nanometres
PROGRESS, BAND, TOUCHED, ARRIVED, HELD, TICKS_TOUCHED, TICKS_BAND, PROGRESS_HAT = range(8)
N_STATE = 8


@njit(cache=True)
def height_over(p, params, p0, n):
    """The tip's height over the surface through params[p0:p0+3] with unit normal params[n:n+3]."""
    h = 0.0
    for k in range(3):
        h += (p[k] - params[p0 + k]) * params[n + k]
    return h


@njit(cache=True)
def path_progress(p, params, p0, u, n, length):
    """The tip's progress along the path (start params[p0:p0+3], unit direction u, surface normal
    n): its projection on the path clamped to [0, length], or -1.0 where the tip lies farther than
    track_tol from the path in the surface's plane (beyond an end: from that end)."""
    s = 0.0
    for k in range(3):
        s += (p[k] - params[p0 + k]) * params[u + k]
    h = height_over(p, params, p0, n)
    s = min(max(s, 0.0), length)
    lat2 = 0.0
    for k in range(3):
        r = p[k] - params[p0 + k] - s * params[u + k] - h * params[n + k]
        lat2 += r * r
    return s if lat2 <= params[TRACK_TOL] * params[TRACK_TOL] else -1.0


@njit(cache=True)
def write_target(params, out, p0, u, n, progress_nm, touched):
    """params[out:out+3] = the target: min(progress + lookahead, length) along the path after first
    contact (the path start before it), press_depth below the surface."""
    sc = 0.0
    if touched == 1:
        sc = min(progress_nm / NM + params[LOOKAHEAD], params[LENGTH])
    d = params[DEPTH]
    for k in range(3):
        params[out + k] = params[p0 + k] + sc * params[u + k] - d * params[n + k]


@cfunc(TASK_KERNEL, cache=True)
def following_kernel(p, twist, wrench, params, state):
    fn = wrench[2]
    length = params[LENGTH]
    if fn > params[ABORT]:
        return KERNEL_END
    in_band = params[LOW] <= fn <= params[HIGH]
    contact = fn >= params[CONTACT] and height_over(p, params, P0_HAT, N_HAT) <= params[ZONE]
    if contact and state[TOUCHED] == 0:
        state[TOUCHED] = 1
    if state[TOUCHED] == 1:
        state[TICKS_TOUCHED] += 1
        if in_band:
            state[TICKS_BAND] += 1
    estimate = params[FROM_ESTIMATE] != 0.0
    if estimate:
        if contact:
            s = path_progress(p, params, P0_HAT, U_HAT, N_HAT, length)
            if s >= 0.0:
                state[PROGRESS_HAT] = max(state[PROGRESS_HAT], np.int64(s * NM))
        write_target(params, GOAL_HAT, P0_HAT, U_HAT, N_HAT, state[PROGRESS_HAT], state[TOUCHED])
    if state[ARRIVED] == 1:
        if in_band:
            state[HELD] += 1
            if state[HELD] >= params[HOLD]:
                return KERNEL_SUCCESS
        else:
            state[HELD] = 0
        return KERNEL_RUN
    if contact:
        s = path_progress(p, params, P0, U, N, length)
        if s >= 0.0:
            s_nm = np.int64(s * NM)
            if s_nm > state[PROGRESS]:
                if in_band:
                    state[BAND] += s_nm - state[PROGRESS]
                state[PROGRESS] = s_nm
    write_target(params, GOAL, P0, U, N, state[PROGRESS], state[TOUCHED])
    if not estimate:
        write_target(params, GOAL_HAT, P0_HAT, U_HAT, N_HAT, state[PROGRESS], state[TOUCHED])
    if state[PROGRESS] >= np.int64((length - params[END_TOL]) * NM):
        if state[BAND] < params[FRACTION] * state[PROGRESS]:
            return KERNEL_END
        state[ARRIVED] = 1
        if params[HOLD] <= 0:
            return KERNEL_SUCCESS
    return KERNEL_RUN
