"""parl.replay.cell_trial's judge: the task's own per-tick rule on positions from another base
frame (the FR3 cell's), without a server: a stand-in cell hands it tips and wrenches."""
from __future__ import annotations

import dataclasses

import numpy as np

from parl.replay.cell_trial import KernelJudge, task_record, twin_episode
from parl.sim.native_loop import KERNEL_END, KERNEL_RUN, KERNEL_SUCCESS
from parl.tasks.peg_in_hole.rules import TaskConfig
from parl.tasks.surface_following.rules import SurfaceFollowingConfig

TO_CELL = np.array([0.05, -0.3, 0.1])        # parl world -> a cell's base frame (any translation)


class StandInCell:
    def __init__(self):
        self.tip = np.zeros(3)

    def tip_pos(self):
        return self.tip.copy()

    def tip_twist(self):
        return np.zeros(6)


def judge_of(cfg, start_mm=(20.0, -10.0), seed=3):
    t = twin_episode(cfg, None, start_mm, seed).sim.task
    return t, KernelJudge(t, -TO_CELL, 0.001)


def test_the_peg_succeeds_after_the_hold_at_the_goal_in_the_cells_frame():
    cfg = dataclasses.replace(TaskConfig(), success_hold=0.05)
    t, judge = judge_of(cfg)
    cell, w = StandInCell(), np.zeros(6)
    cell.tip = t.goal + TO_CELL                     # the goal, seen from the cell
    judge(cell, w)
    assert judge.ticks == 0                         # idle before the episode starts
    judge.start()
    for _ in range(49):
        judge(cell, w)
    assert judge.verdict == KERNEL_RUN and judge.ticks == 49
    judge(cell, w)
    assert judge.verdict == KERNEL_SUCCESS and judge.ticks == 50       # 0.05 s at 1 kHz
    judge(cell, w)
    assert judge.ticks == 50                        # a verdict ends the judging
    assert np.allclose(judge.tip, t.goal)


def test_a_tip_outside_the_tolerance_never_succeeds_and_the_peak_force_is_kept():
    t, judge = judge_of(dataclasses.replace(TaskConfig(), success_hold=0.01))
    cell = StandInCell()
    cell.tip = t.goal + TO_CELL + np.array([t.cfg.success_lateral_tol + 1e-3, 0.0, 0.0])
    judge.start()
    for k in range(100):
        judge(cell, np.array([0.0, 0.0, 3.0 if k == 40 else 1.0, 0, 0, 0]))
    assert judge.verdict == KERNEL_RUN and judge.peak_force == 3.0


def test_surface_following_progress_and_band_from_the_cells_frame():
    """A probe sliding along the episode's true path (its offset, height and tilt) at 8 N: the
    judge's progress is the path covered, all of it in the band; a 40 N spike ends the episode."""
    cfg = SurfaceFollowingConfig()
    t, judge = judge_of(cfg)
    P = t.kernel_params
    from parl.tasks.surface_following import kernel as K
    p0, u = P[K.P0:K.P0 + 3].copy(), P[K.U:K.U + 3].copy()
    cell, w = StandInCell(), np.array([0.0, 0.0, 8.0, 0, 0, 0])
    judge.start()
    for s in np.linspace(0.0, 0.04, 401):
        cell.tip = p0 + s * u + TO_CELL
        judge(cell, w)
    rec = task_record(t)
    assert judge.verdict == KERNEL_RUN
    assert abs(rec["path_progress"] - 0.04 / cfg.path_length) < 1e-6
    assert rec["band_path_fraction"] == 1.0 and rec["band_time_fraction"] == 1.0
    # the moving target leads the progress by the lookahead, press_depth below the true surface
    assert np.allclose(t.goal, p0 + (0.04 + cfg.lookahead) * u - cfg.press_depth * P[K.N:K.N + 3], atol=1e-8)
    judge(cell, np.array([0.0, 0.0, cfg.force_abort + 10.0, 0, 0, 0]))
    assert judge.verdict == KERNEL_END and judge.peak_force == cfg.force_abort + 10.0


def test_off_the_path_laterally_nothing_counts():
    t, judge = judge_of(SurfaceFollowingConfig())
    from parl.tasks.surface_following import kernel as K
    P = t.kernel_params
    p0, u = P[K.P0:K.P0 + 3].copy(), P[K.U:K.U + 3].copy()
    side = np.array([0.0, t.cfg.track_tol + 1e-3, 0.0])
    cell = StandInCell()
    judge.start()
    for s in np.linspace(0.0, 0.04, 101):
        cell.tip = p0 + s * u + side + TO_CELL
        judge(cell, np.array([0.0, 0.0, 8.0, 0, 0, 0]))
    assert task_record(t)["path_progress"] == 0.0


def test_the_judge_ends_the_episode_at_the_tasks_timeout_in_physics_steps():
    """However many commands the client gets through, the episode lasts the task's timeout of the
    robot's physics steps, as in training."""
    t, judge = judge_of(dataclasses.replace(TaskConfig(), timeout=0.2, success_hold=0.1))
    cell = StandInCell()
    cell.tip = t.goal + TO_CELL + np.array([0.0, 0.0, 0.05])     # far above the goal: no verdict
    judge.start()
    for _ in range(300):
        judge(cell, np.zeros(6))
    assert judge.verdict == KERNEL_RUN and judge.done and judge.ticks == 200
