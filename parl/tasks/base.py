"""What a task is: the one contract between a contact task and the task-agnostic rest of parl.

The simulator (parl.sim.world.ImpedanceSim) is a Panda with the impedance controller and the
F/T sensor in a world the task fills; the env (parl.envs.impedance.ImpedanceEnv) runs an action
interface on it. A task supplies, in one class:

  config_cls             its config dataclass (conf/task/<name>.yaml: `env.task` in the run
                         config; validate() names the field and its allowed range)
  scene_xml()            its scene: the MJCF of the whole world, built from its parameters
                         (parl.sim.robot_scene.robot_scene_xml puts the task's tool under the F/T
                         sensor and its bodies in the world), with tip_site / tool_body named
  bind(scene)            looks up its own bodies / geoms in the compiled model, once
  start_tip, workspace   where the tool tip starts; the box X every reference is clipped to
  check_episode(episode), reset(rng, scene, **episode)
                         its episode distribution: validates the reset keywords, draws (or takes
                         from them) the episode, places the world in scene.data (mocap bodies),
                         fills goal / goal_hat in place
  kernel, kernel_params, kernel_state
                         the compiled per-tick success / termination rule the 1 kHz loop calls
                         (a numba cfunc of parl.sim.native_loop.TASK_KERNEL) and its arrays
  reward(tip, success)   the reward at the end of each decision
  observer, state_observations, write_state_observation(out, sim, obs_scale, v_scale)
                         the robot-state part of the policy's observation and its estimates: a
                         StateObserver (numpy only) that the env writes from the simulator (noise
                         drawn from the sim's generator) and the robot runtime from a measured
                         state, found there by the task name policy.json gives (OBSERVERS)
  grid_episode(offset_m) the evaluation protocol: which reset keywords a grid position means;
                         check_eval_grid(cfg, grid_mm) refuses a grid outside the training draws;
                         phases, phase_bounds(traj) cut an evaluated episode into the task's
                         phases for the held-out phase metrics (parl.evaluation.phases; none by
                         default)
  episode_record()       the task's outcome of an episode (channels its metrics read), added to
                         the env's episode trajectory
  view_point(), frame_origin, frame_description, export_reference(), parameters(), make_sim(gains)
                         what the camera looks at, what policy.json says about the task frame and
                         goal, the task's parameters (policy.json "task", with its name), and the
                         simulator class (ImpedanceSim, or a subclass of the task's)
  metrics                the columns it adds to the logs: per-episode evaluation metrics
                         (parl.evaluation.registry.Metric), registered when the task class is
                         (eval.csv columns of its own runs only, after the others; averaged and
                         tabled by the report like any registered metric); none for peg-in-hole, whose metrics are the built-in
                         ones. train.csv's columns are the same for every task
                         (parl.csv_schema: return, success, distance and error to the goal)

`goal` (3,) is the point the task's success is measured against and `goal_hat` (3,) its estimate
that the interfaces' laws see (parl.interfaces.context.LawContext: PA-RL's field attracts to it).
A task may move both during the episode, in place (surface_following's kernel writes them at
every tick: a target that leads along a path).
Tasks are found by name (conf `env.task.name`) in TASKS, or imported from `env.task.cls`
("package.module.Class", like `action.cls`) for a task defined outside parl (parl.tasks.registry;
docs/adding_a_task.md).
"""
from __future__ import annotations

import dataclasses
from abc import ABC, abstractmethod
from dataclasses import dataclass, replace
from typing import Any, ClassVar, Optional

import numpy as np

from parl.code_trust import PluginDeclarationError
from parl.config_fields import POSITIVE, setting


@dataclass(frozen=True)
class StateObservation:
    """One robot-state entry of the observation: its key, size, definition and unit (policy.json)."""

    key: str
    dim: int
    definition: str
    unit: str


@dataclass
class ObsScale:
    """Divisors that bring the robot-state observation to O(1) for a network (env.obs_scale)."""

    length: float = setting(0.05, "m, divisor of goal_rel", POSITIVE)
    force: float = setting(10.0, "N, divisor of the wrench's force", POSITIVE)
    torque: float = setting(1.0, "N m, divisor of the wrench's torque", POSITIVE)
    # m/s, tcp_vel: its own field, no longer env.bounds.v_max (a safety bound), whose value it keeps
    # by default so results do not move; null: env.bounds.v_max, what configs before it ran with
    velocity: Optional[float] = setting(0.03, "m/s, divisor of the tcp_vel observation; null: env.bounds.v_max",
                                        POSITIVE, legacy=None)

    def velocity_scale(self, v_max: float) -> float:
        """The tcp_vel divisor: `velocity`, or the reference's v_max where it is null."""
        return float(v_max) if self.velocity is None else float(self.velocity)


class StateObserver(ABC):
    """A task's robot-state observation, numpy only (no MuJoCo, numba or torch): the one builder the
    env's task writes from the simulator (Task.write_state_observation) and the robot runtime
    (parl.deploy.runtime) writes from a measured robot state, in state_observations order.

    Registered under its task's name (register_observer, from the task's numpy module, or
    register with the task class), so the runtime finds the task policy.json names without
    importing the task's simulator side. Built from the task's parameters: the config's fields in
    the env, policy.json "task" on the robot."""

    state_observations: ClassVar[tuple[StateObservation, ...]]

    def __init__(self, params: dict | None = None):
        self.params = dict(params or {})

    @abstractmethod
    def scales(self, obs_scale: ObsScale, v_scale: float) -> dict[str, float | list[float]]:
        """The divisor of each state_observations entry (per axis where it differs; policy.json)."""

    @abstractmethod
    def write(self, out: np.ndarray, goal_hat, tip_pos, tip_vel, wrench, obs_scale: ObsScale, v_scale: float,
              goal_noise=None) -> None:
        """out[0:state_dim] = the scaled robot-state observation from the goal estimate goal_hat
        (3,) m, the tip's position (3,) m and velocity (3,) m/s and the tared F/T reading (6,)
        N, N m; goal_noise: (3,) m the env adds to its goal observation (None on the robot)."""

    def start(self, goal_hat) -> np.ndarray:
        """A new episode with the goal estimate goal_hat (the robot runtime's, at its first tick);
        returns the goal the laws and the observation use first (goal_hat for a fixed goal)."""
        return np.asarray(goal_hat, dtype=np.float64)

    def target(self, tip_pos, wrench) -> np.ndarray | None:
        """The goal after a tick that ended in this measured state (tip m, tared F/T reading N,
        N m), for a task whose target moves with the robot state as its kernel moves it in
        training (surface following); None: the goal stays (the default)."""
        return None

    def workspace_origin(self, goal_hat: np.ndarray) -> np.ndarray | None:
        """The task frame's origin (Task.frame_origin: where policy.json's workspace box is placed)
        estimated from the goal estimate, for a robot side that gives none; None: it must give one."""
        return None


OBSERVERS: dict[str, type[StateObserver]] = {}


def register_observer(task_name: str, cls: type[StateObserver]) -> type[StateObserver]:
    """Make `cls` the robot-state observer of the task `task_name` (from the task's numpy module)."""
    OBSERVERS[task_name] = cls
    return cls


# Task.reward_at_rest: the success decision's dense reward again (a reward of the state) | nothing
REWARDS_AT_REST = ("dense", "none")


class Task(ABC):
    """A contact task (module docstring). Subclasses set name, config_cls, tip_site, tool_body,
    and observer (its StateObserver class; state_observations follow from it)."""

    name: ClassVar[str]
    config_cls: ClassVar[type]
    tip_site: ClassVar[str]            # the site the impedance controller drives (tool tip)
    tool_body: ClassVar[str]           # the body the F/T sensor carries (its payload)
    observer: ClassVar[type[StateObserver] | None] = None   # the robot-state observation (env and robot)
    state_observations: ClassVar[tuple[StateObservation, ...]]
    metrics: ClassVar[tuple] = ()      # parl.evaluation.registry.Metric, registered with the class
    # what resting where the tool succeeded pays per decision, for algo.success_value=absorbing
    # (parl.training.success_value): "dense", the success decision's reward less its bonus again (a
    # reward of where the tool is, as the peg's); "none" (a reward of what a decision changes)
    reward_at_rest: ClassVar[str] = "dense"

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if cls.reward_at_rest not in REWARDS_AT_REST:   # at the class, not at the first training batch
            raise PluginDeclarationError(f"{cls.__qualname__}.reward_at_rest={cls.reward_at_rest!r}: "
                                         f"allowed: {', '.join(REWARDS_AT_REST)}")
        if cls.observer is not None and "state_observations" not in cls.__dict__:
            cls.state_observations = cls.observer.state_observations

    def __init__(self, cfg=None):
        self.cfg = cfg if cfg is not None else self.config_cls()
        if hasattr(self.cfg, "validate"):
            self.cfg.validate()
        self.goal = np.zeros(3)
        self.goal_hat = np.zeros(3)
        self.state_observer = self.make_observer()

    def make_observer(self) -> StateObserver | None:
        """The robot-state observer of this task's policies, from its parameters (None: a robot
        could not build their observation, for the reason `no_observer_reason` gives)."""
        return None if self.observer is None else self.observer(self.parameters())

    no_observer_reason: ClassVar[str] = "it declares no robot-state observer (Task.observer)"

    def parameters(self) -> dict:
        """The task's parameters: its config's fields (policy.json "task", besides the name)."""
        return dataclasses.asdict(self.cfg) if dataclasses.is_dataclass(self.cfg) else {}

    # -- scene ------------------------------------------------------------------------------------
    @abstractmethod
    def scene_xml(self) -> str:
        """The MJCF of the world with this task in it."""

    def bind(self, scene) -> dict[str, int]:
        """Called once with the compiled scene: look up the task's own ids; the returned names
        are added to scene.ids (for tools that address them by name)."""
        return {}

    @abstractmethod
    def start_tip(self, scene) -> np.ndarray:
        """(3,) the tool tip's start position, m."""

    @abstractmethod
    def workspace(self, scene) -> tuple[np.ndarray, np.ndarray]:
        """(low, high) corners of the workspace box X, m."""

    def make_sim(self, gains=None):
        """The simulator of this task (a parl.sim.world.ImpedanceSim; a task may return a
        subclass with accessors of its own)."""
        from parl.sim.world import ImpedanceSim
        return ImpedanceSim(self, gains)

    # -- episode ----------------------------------------------------------------------------------
    @property
    def timeout(self) -> float:
        return float(self.cfg.timeout)

    @property
    def saturation_limit(self) -> float:
        """Seconds of continuous torque clipping that count as a simulation fault."""
        return float(self.cfg.saturation_limit)

    @property
    def frozen_noise(self) -> bool:
        return bool(getattr(self.cfg, "frozen_noise", False))

    def sensor_noise(self) -> tuple[float, float]:
        """(force std N, torque std N m) of the F/T observation noise."""
        if self.frozen_noise:
            return 0.0, 0.0
        return float(self.cfg.force_noise_std), float(self.cfg.torque_noise_std)

    @abstractmethod
    def reset(self, rng: np.random.Generator, scene, **episode) -> None:
        """New episode: draw it (keywords fix parts of it), place the world in scene.data (before
        the sim's mj_forward), fill goal and goal_hat in place and reset kernel_params/state."""

    def check_episode(self, episode: dict) -> dict:
        """The reset keywords, validated (ValueError/TypeError naming the keyword)."""
        if episode:
            raise TypeError(f"{type(self).__name__}.reset: unknown argument(s) {sorted(episode)}")
        return episode

    # -- the per-tick rule -----------------------------------------------------------------------
    kernel: Any = None                 # numba cfunc of parl.sim.native_loop.TASK_KERNEL
    kernel_params: np.ndarray          # float64, C-contiguous, updated in place (the loop holds it)
    kernel_state: np.ndarray           # int64, C-contiguous, zeroed by the sim at every reset

    # -- reward, observations --------------------------------------------------------------------
    @abstractmethod
    def reward(self, tip: np.ndarray, success: bool) -> float:
        """The reward at the end of a decision."""

    @property
    def success_bonus(self) -> float:
        """The reward a success adds (the training loop's success-value bookkeeping)."""
        return float(getattr(self.cfg, "success_bonus", 0.0))

    def write_state_observation(self, out: np.ndarray, sim, obs_scale, v_scale: float) -> None:
        """out[0:state_dim] = the scaled robot-state observation, in state_observations order;
        estimates and noise drawn from sim.rng in a fixed order. Default: the observer's write
        from the simulator's state, the F/T reading with its noise (sim.observe_wrench) drawn
        first, then the goal observation's (goal_noise)."""
        if self.state_observer is None:
            raise NotImplementedError(f"{type(self).__name__}: set observer (a StateObserver) or "
                                      "override write_state_observation")
        w = sim.observe_wrench()
        self.state_observer.write(out, self.goal_hat, sim.tip_pos, sim.tip_vel, w, obs_scale, v_scale,
                                  self.goal_noise(sim))

    def goal_noise(self, sim) -> np.ndarray | None:
        """(3,) m of per-observation noise on the goal observation, from sim.rng: N(0, 1) times the
        config's goal_obs_noise_std (None with frozen noise or without that field)."""
        std = getattr(self.cfg, "goal_obs_noise_std", None)
        if self.frozen_noise or std is None:
            return None
        return sim.rng.normal(0.0, 1.0, 3) * np.asarray(std)

    @classmethod
    def state_dim(cls) -> int:
        return sum(e.dim for e in cls.state_observations)

    def view_point(self) -> np.ndarray:
        """(3,) what the overview camera looks at this episode (parl.sim.camera)."""
        return self.goal

    def episode_record(self) -> dict:
        """The task's own outcome of the episode so far (scalars or per-tick arrays), added to the
        env's episode trajectory: the channels its metrics read (none for peg-in-hole)."""
        return {}

    # -- export (policy.json) ----------------------------------------------------------------------
    @property
    def frame_origin(self) -> np.ndarray:
        """(3,) the point the exported workspace is given relative to (the task frame's origin)."""
        return np.zeros(3)

    frame_description: ClassVar[str] = "the simulation's world origin"

    def export_reference(self) -> dict:
        """The task's entries of policy.json's "reference" block (how the robot side places the goal)."""
        return {}

    # -- evaluation protocol -----------------------------------------------------------------------
    def grid_episode(self, offset_m: np.ndarray) -> dict:
        """The reset keywords of the evaluation grid position `offset_m` (x, y in m)."""
        return {}

    @classmethod
    def check_eval_grid(cls, cfg, grid_mm) -> None:
        """ValueError if the evaluation grid (mm) lies outside what the task trains on."""

    # The phases phase_bounds gives, in order: name -> what the phase is, in a phrase (the held-out
    # page's reading of its phase columns); none by default.
    phases: ClassVar[dict[str, str]] = {}

    def phase_bounds(self, traj: dict):
        """Where this task's phases lie in one evaluated episode (its 1 kHz trajectory, with
        "goal"): a parl.evaluation.phases.PhaseBounds of the phases (named [start, stop) tick
        slices) and events (named ticks; "touch", the first contact, adds the landing's speed and
        peak force), measured by the held-out evaluation's phase metrics (parl.replay.heldout);
        None (the default): a task without phases."""
        return None



TASKS: dict[str, type[Task]] = {}


def register(cls: type[Task]) -> type[Task]:
    """Add a Task class to TASKS under its name, its observer to OBSERVERS (unless its numpy module
    registered it already) and its metrics to the evaluation's registry (once: a metric already
    registered under that name is kept)."""
    TASKS[cls.name] = cls
    if cls.observer is not None:
        OBSERVERS.setdefault(cls.name, cls.observer)
    if cls.metrics:
        from parl.evaluation import registry
        for m in cls.metrics:   # columns of this task's runs only (Metric.task)
            if m.name not in registry.names():
                registry.register(m if m.task else replace(m, task=cls.name))
    return cls
