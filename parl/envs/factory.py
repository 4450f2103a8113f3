"""make_env: the task's env wrapped in its action interface's transform; observation_keys: which of
its observation entries the policy reads and which are ground truth."""
from __future__ import annotations

from dataclasses import dataclass

from torchrl.envs import TransformedEnv

from parl.control.reference import ReferenceBounds
from parl.envs.impedance import BOOKKEEPING_KEYS, PRIVILEGED_KEYS, ImpedanceEnv
from parl.interfaces import get_interface
from parl.interfaces.transform import InterfaceTransform
from parl.sim.impedance import ImpedanceGains
from parl.tasks.base import ObsScale
from parl.tasks.registry import make_task


def make_env(action: str = "apf", action_kwargs: dict | None = None, task=None,
             gains: ImpedanceGains | None = None, bounds: ReferenceBounds | None = None,
             obs_scale: ObsScale | None = None, seed: int | None = None) -> TransformedEnv:
    """The env the policy sees: normalized actions in [-1, 1], one flat `observation` vector.
    task: a parl.tasks.base.Task, a registered task's config dataclass, or None (peg-in-hole).

    The episode return is tracked by the base env (`episode_reward`) rather than by a RewardSum
    transform, and no StepCounter/InitTracker is added: each transform adds per-decision overhead
    that matters at 62.5 Hz, and nothing downstream needs them.
    """
    interface = get_interface(action, **(action_kwargs or {}))
    base = ImpedanceEnv(make_task(task), interface, gains, bounds, obs_scale, seed=seed)
    return TransformedEnv(base, InterfaceTransform(interface))


def interface_transform(env: TransformedEnv) -> InterfaceTransform:
    """The InterfaceTransform of an env built by make_env (whether or not more transforms were appended)."""
    t = env.transform
    found = [t] if isinstance(t, InterfaceTransform) else [x for x in t if isinstance(x, InterfaceTransform)]
    if len(found) != 1:
        raise ValueError(f"expected exactly one InterfaceTransform on the env, found {len(found)}")
    return found[0]


@dataclass(frozen=True)
class ObservationKeys:
    """The entries of a make_env env's observation spec, by who may read them.

    policy      "observation": the flat policy input (float32, size of the interface), what the
                actor and critics read; concatenated from `parts` in order
    parts       the entries `policy` is made of (the interface's obs_keys)
    state       other robot-state entries the interface does not feed the policy (e.g. tcp_vel,
                last_action for PA-RL): measurable on the robot, so no leak, but not its input
    privileged  ground truth no policy may see: success, distance and goal_err_xy (to the true
                goal; the policy sees only the noisy estimate, goal_rel)
    bookkeeping sim_error, physics_steps, episode_reward (logging)
    """

    policy: str
    parts: tuple[str, ...]
    state: tuple[str, ...]
    privileged: tuple[str, ...]
    bookkeeping: tuple[str, ...]


def observation_keys(env: TransformedEnv) -> ObservationKeys:
    """Which observation entry of `env` (built by make_env) is which (ObservationKeys). Concatenate
    `env.observation_spec` keys yourself and you leak the goal; read `td[keys.policy]`."""
    base = env.base_env
    parts = tuple(base.interface.obs_keys)
    robot = [e.key for e in base.task.state_observations] + ["last_action", *base.interface.extra_observation_dims()]
    state = tuple(k for k in robot if k not in parts)
    return ObservationKeys("observation", parts, state, PRIVILEGED_KEYS, BOOKKEEPING_KEYS)
