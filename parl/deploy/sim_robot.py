"""SimRobot: the RobotInterface over the MuJoCo simulation of a task (Task.make_sim; peg-in-hole's
PegInHoleSim by default).

The task frame is MuJoCo's world frame. `command` sets the gains and moves the equilibrium for
`steps_per_command` physics steps (10 x 1 ms: the 100 Hz contract) while the 1 kHz Cartesian
impedance controller recomputes the torque every step. With `integration="tick"` (the default,
the training env's default) the equilibrium moves linearly from where it is to the commanded
x_d over the period, one step per tick (parl.deploy.robot, "Commands"); with "update" it is held
at the commanded x_d, xdot_d for the period (a jump per command). Episode bookkeeping (success held for 2 s, timeout,
simulation faults) is the simulator's own (the task's kernel); `done` says when it ended the episode.

`read_state` reports the state at the current simulation time: tip position and velocity from
the current joint positions and velocities (forward kinematics and the site Jacobian), and the
tared wrench of the physics step that just ended (a sensor sample needs the dynamics), with the
Table I sensor noise unless the task's noise is frozen.
"""
from __future__ import annotations

import mujoco
import numpy as np

from parl.control.reference import BoundedReference
from parl.deploy.robot import COMMAND_PERIOD, RobotState
from parl.deploy.safety import simulation_cell
from parl.sim.model import NJ
from parl.sim.impedance import ImpedanceGains
from parl.sim.world import AdvanceResult
from parl.tasks.registry import make_task


class SimRobot:
    """A simulated Panda with a task's tool, behind the RobotInterface (see parl.deploy.robot).
    task: a parl.tasks.base.Task, a task config dataclass, or None (peg-in-hole's defaults)."""

    def __init__(self, task=None, gains: ImpedanceGains | None = None,
                 steps_per_command: int | None = None, seed: int = 0, integration: str = "tick"):
        if integration not in ("tick", "update"):
            raise ValueError(f"integration={integration!r}: allowed: tick, update")
        self.integration = integration
        self.sim = make_task(task).make_sim(gains)
        self.sim.seed(seed)
        n = int(round(COMMAND_PERIOD / self.sim.dt)) if steps_per_command is None else int(steps_per_command)
        if n < 1:
            raise ValueError(f"steps_per_command={steps_per_command}: must be >= 1")
        self.steps_per_command = n
        self._site = self.sim.scene.ids.tip
        self._jacp = np.zeros((3, self.sim.m.nv))
        self.done = True
        self.result = AdvanceResult()
        # The robot's equilibrium between commands (tick integration): no bounds of its own (the
        # runtime's commands carry them), a box far beyond the cell only because one is required.
        far = np.full(3, 1e3)
        self._equilibrium = BoundedReference(None, None, -far, far, self.sim.dt)

    @property
    def command_period(self) -> float:
        """s, the control period (steps_per_command physics steps): the one PolicyRuntime must run at."""
        return self.steps_per_command * self.sim.dt

    @property
    def sensor_axes(self) -> np.ndarray:
        """(3, 3) the F/T sensor's axes in the task frame at the start orientation (the training
        sensor's: the same scene)."""
        return self.sim.sensor_axes.copy()

    @property
    def equilibrium(self) -> np.ndarray:
        """(3,) m, task frame: the equilibrium the controller tracks now (the runtime starts there)."""
        return self._equilibrium.x_d.copy()

    @property
    def safety(self):
        """The simulated cell's own bounds (parl.deploy.safety.simulation_cell): its workspace box
        and limits wide enough that the policy's trained bounds are the ones that bind."""
        return simulation_cell(self.sim.ws_low, self.sim.ws_high)

    @property
    def goal_hat(self) -> np.ndarray:
        """The estimated goal of this episode (what a perception system would hand the runtime)."""
        return self.sim.goal_hat.copy()

    @property
    def frame_origin(self) -> np.ndarray:
        """The task frame's origin (Task.frame_origin: what policy.json's workspace is relative to)."""
        return np.array(self.sim.task.frame_origin, dtype=float)

    @property
    def nominal_hole_top(self) -> np.ndarray:
        """Peg-in-hole's name of frame_origin: where the hole nominally is."""
        return self.frame_origin

    def reset(self, **episode) -> None:
        """New episode, drawn by the task (keywords fix parts of it, Task.reset; peg-in-hole:
        hole_offset and estimate_error, m, x/y)."""
        self.sim.reset(**episode)
        self.done = False
        self.result = AdvanceResult()
        self._equilibrium.reset(self.sim.controller.x_d)    # the tip at reset (ImpedanceSim.reset)

    # -- RobotInterface -----------------------------------------------------------------------
    def read_state(self) -> RobotState:
        s, m, d = self.sim, self.sim.m, self.sim.d
        wrench = s.observe_wrench().copy()          # before the kinematics below: uses the step's frame
        mujoco.mj_kinematics(m, d)                  # site pose of the current qpos (mj_step2 left it one step behind)
        mujoco.mj_comPos(m, d)                      # cdof / subtree_com for the Jacobian
        mujoco.mj_jacSite(m, d, self._jacp, None, self._site)
        return RobotState(time=s.tick * s.dt, tip_pos=d.site_xpos[self._site].copy(),
                          tip_vel=self._jacp @ d.qvel, wrench=wrench, q=d.qpos[:NJ].copy(), dq=d.qvel[:NJ].copy())

    def command(self, x_d, xdot_d, stiffness=None, damping=None) -> None:
        if self.done:
            raise RuntimeError("SimRobot: the episode is over (success, timeout or fault); call reset()")
        x_d = np.array(x_d, dtype=np.float64)
        xdot_d = np.array(xdot_d, dtype=np.float64)
        for name, v in (("x_d", x_d), ("xdot_d", xdot_d)):
            if v.shape != (3,) or not np.all(np.isfinite(v)):
                raise ValueError(f"SimRobot.command: {name}={v.tolist()}; allowed: 3 finite values")
        ctrl = self.sim.controller
        if (stiffness is None) != (damping is None):
            raise ValueError("SimRobot.command: give both stiffness and damping, or neither")
        if stiffness is None:
            ctrl.reset_gains()
        else:
            K, D = np.array(stiffness, dtype=np.float64), np.array(damping, dtype=np.float64)
            if K.shape != (3,) or D.shape != (3,) or not (np.all(K > 0) and np.all(D > 0)):
                raise ValueError(f"SimRobot.command: stiffness={K.tolist()} damping={D.tolist()}; allowed: 3 values > 0 each")
            ctrl.set_translational_gains(K, D)
        n = self.steps_per_command
        if self.integration == "tick":
            ramp = (x_d - self._equilibrium.x_d) / (n * self.sim.dt)
            res = self.sim.advance(n, lambda p, v: ramp, n, self._equilibrium)
        else:
            res = self.sim.advance(n, lambda p, v: (x_d, xdot_d), n)
        self.result = res
        # the task's own end counts too (surface following: force above force_abort, the path end
        # reached outside the band), as it ends an env episode
        self.done = bool(res.success or res.task_end or res.timeout or res.sim_error)

    def trajectory(self) -> dict:
        """The episode so far at 1 kHz (ImpedanceSim.episode_trajectory)."""
        return self.sim.episode_trajectory()
