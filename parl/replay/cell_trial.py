"""One transfer trial on franky-sim's FR3 (parl.deploy.franky_cell), judged by the task's own rule.

The trial is the twin of the SimRobot trial with the same seed and start offset: a SimRobot is
reset exactly as that trial is, and what its reset drew is placed in the cell -- the task world's
pose (peg-in-hole: the hole moved by -start; surface following: the plate's offset, height and
tilt) and the goal estimate handed to the runtime, with its error. The reset's task object then
judges the cell's run: its compiled per-tick rule (Task.kernel, the function training's 1 kHz loop
calls) runs after every 1 ms physics step of the cell's server on the tool tip, its twist and the
tared F/T wrench, the positions moved from the cell's base frame into parl's world frame (the two
differ by a translation: the cell places the task frame's origin, parl's scene has it at
Task.frame_origin). So success, a task's own end (surface following's force abort, a path covered
outside the band), surface following's moving target and the task's record (path progress, band
fractions) follow the rule the policy was trained and evaluated under, at its rate.

Per trial, as a SimRobot trial reports it: success; completion time (the step the rule declared
success, from the episode's start: for peg-in-hole the end of the hold, as in training); final
distance (the tip to the task's true goal at the end: surface following's is the moving target);
peak force (the largest |f| of the noise-free F/T sensor over the 1 kHz steps; peak_force_true the
same); sim_time; sim_error (a safety stop); and Task.episode_record()'s scalars.
"""
from __future__ import annotations

import math

import numpy as np

from parl.deploy.franky_cell import FrankySimCell, cell_layout
from parl.deploy.robot import SafetyStop
from parl.deploy.runtime import PolicyRuntime, run_robot_episode
from parl.deploy.sim_robot import SimRobot
from parl.sim.native_loop import KERNEL_RUN, KERNEL_SUCCESS


class KernelJudge:
    """The task's per-tick rule on the cell: a FrankySimCell step hook (its server thread).

    task: the parl Task of the paired SimRobot's reset (its kernel_params and kernel_state are
    this episode's; the judge advances them). to_task: (3,) added to a cell position to give
    parl's world position. Idle until start(); it stops after a verdict other than KERNEL_RUN or
    at the task's timeout in physics steps (the episode's length is the robot's time, as in
    training, however many commands a loaded client gets through in it)."""

    def __init__(self, task, to_task: np.ndarray, dt: float):
        self.task = task
        self.to_task = np.asarray(to_task, dtype=np.float64)
        self.dt = float(dt)
        self.max_ticks = int(round(task.timeout / self.dt))
        self.running = False
        self.verdict = KERNEL_RUN
        self.ticks = 0
        self.peak_force = 0.0
        self.tip = np.zeros(3)          # parl's world frame, at the last judged step

    def start(self) -> None:
        """The episode starts at the next physics step (tick 0, as training's loop counts)."""
        self.task.kernel_state[:] = 0
        self.verdict, self.ticks, self.peak_force = KERNEL_RUN, 0, 0.0
        self.running = True

    def __call__(self, cell: FrankySimCell, wrench: np.ndarray) -> None:
        if not self.running or self.done:
            return
        self.tip = np.ascontiguousarray(cell.tip_pos() + self.to_task)
        w = np.ascontiguousarray(wrench, dtype=np.float64)
        self.peak_force = max(self.peak_force, float(np.linalg.norm(w[:3])))
        t = self.task
        self.verdict = int(t.kernel(self.tip, np.ascontiguousarray(cell.tip_twist()), w, t.kernel_params,
                                    t.kernel_state))
        self.ticks += 1

    @property
    def done(self) -> bool:
        """A verdict, or the timeout reached."""
        return self.verdict != KERNEL_RUN or self.ticks >= self.max_ticks


def twin_episode(task, gains, start_mm, seed: int) -> SimRobot:
    """The SimRobot reset exactly as the paired trial's (same seed, the start offset as the task's
    grid position: the world moved by -start)."""
    ref = SimRobot(task, gains, seed=seed)
    ref.reset(**ref.sim.task.grid_episode(-np.asarray(start_mm, float) / 1000.0))
    return ref


def run_franky_trial(art, task, gains, start_mm, seed: int, wrap_policy=None, joint_friction: float = 1.0,
                     robot_options=None, limits: str = "simulation") -> dict:
    """One trial of the exported policy `art` on the FR3 cell (module docstring); wrap_policy:
    optional callable(runtime) -> policy replacing runtime.policy (SortedObsPolicy);
    joint_friction: FrankySimCell's scale of the FR3's joint friction; robot_options: keyword
    arguments of the cell's FrankyRobot (its law, franky's gains_time_constant); limits: the
    cell's speed and lead limits (FrankySimCell.safety): by default the simulated cell's, those
    of the paired SimRobot trial, so the two trials differ by the robot alone."""
    ref = twin_episode(task, gains, start_mm, seed)
    t = ref.sim.task
    world = ref.sim.m.body(cell_layout(task).world_body).mocapid[0]
    with FrankySimCell(task=task, joint_friction=joint_friction) as cell:
        to_cell = cell.nominal_origin - np.asarray(t.frame_origin, float)
        cell.set_hole(ref.sim.d.mocap_pos[world] + to_cell, ref.sim.d.mocap_quat[world])
        rt = PolicyRuntime(art, ref.goal_hat + to_cell, safety=cell.safety(limits), workspace_origin=cell.nominal_origin)
        if wrap_policy is not None:
            rt.policy = wrap_policy(rt)
        robot = cell.connect(rt.nominal_gains, **(robot_options or {}))
        robot.start()
        robot.move_to(cell.start_tip(), speed=0.03)
        judge = KernelJudge(t, -to_cell, ref.sim.dt)
        cell.step_hooks.append(judge)
        rt.reset()
        judge.start()
        stop = ""
        try:
            # the judge ends the episode at the timeout; the command count only bounds a stalled robot
            log = run_robot_episode(robot, rt, 2 * int(round(t.timeout / rt.period)), done=lambda: judge.done)
        except SafetyStop as e:
            stop, log = f"safety stop: {e}", e.log
        judge.running = False
        robot.hold()
        cell.step_hooks.remove(judge)
    success = judge.verdict == KERNEL_SUCCESS and not stop
    return {"seed": seed, "success": int(success), "final_distance": float(np.linalg.norm(judge.tip - t.goal)),
            "peak_force": judge.peak_force, "peak_force_true": judge.peak_force,
            "completion_time": round(judge.ticks * judge.dt, 3) if success else math.nan,
            "sim_time": round(judge.ticks * judge.dt, 3) if len(log["time"]) else 0.0,
            "sim_error": stop, **task_record(t)}


def task_record(task) -> dict:
    """The scalars of the task's episode record (surface following: path progress, band fractions)."""
    return {k: float(v) for k, v in task.episode_record().items() if np.ndim(v) == 0}
