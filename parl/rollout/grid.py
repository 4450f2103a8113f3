"""The paper's fixed-grid evaluation: task offsets on a grid (the task says what a grid position
means as reset keywords: Task.grid_episode), several trials per position, deterministic
policy; the rest of the episode draw and observation noise resampled per episode from fixed
seeds (episode k of every evaluation uses seed base + k, for every method and training seed)."""
from __future__ import annotations

import itertools

import numpy as np
import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModuleBase
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.modules import ProbabilisticActor

from parl.agents.deterministic import plain_policy
from parl.envs.factory import interface_transform
from parl.envs.impedance import ImpedanceEnv
from parl.evaluation.registry import episode_metrics
from parl.interfaces.transform import InterfaceTransform


def grid_positions(grid_mm) -> list[tuple[float, float]]:
    return [(x, y) for x, y in itertools.product(grid_mm, grid_mm)]


def grid_episodes(grid_mm, trials: int, seed: int) -> list[tuple[int, tuple[float, float], int]]:
    """The evaluation's episodes in order, as (episode seed, grid offset (x, y) in mm, trial): episode k
    uses seed + k, trials consecutive episodes per grid position. Every tool that replays an
    evaluation episode (parl.replay.probe's callers) takes its seed and offset from here."""
    cells = [(xy, trial) for xy in grid_positions(grid_mm) for trial in range(int(trials))]
    return [(int(seed) + k, xy, trial) for k, (xy, trial) in enumerate(cells)]


def drawn_episodes(n: int, seed: int) -> list[tuple[int, None, int]]:
    """n episodes of the task's own draw, as (episode seed, None, k): episode k uses seed + k and
    is reset without grid keywords, so the task draws its whole episode (its goal's offset and
    every other draw) as in training; `evaluate`
    takes these beside grid_episodes' (the held-out off-grid set, parl.replay.heldout)."""
    return [(int(seed) + k, None, k) for k in range(int(n))]


def observation_policy(policy):
    """observation tensor -> normalized action. parl's TanhNormal actor becomes its deterministic
    head as a plain module (parl.agents.deterministic.plain_policy: the same arithmetic as TorchRL's
    DETERMINISTIC path, without building a distribution and a TensorDict per decision); any other
    TensorDict policy is called on {"observation": obs} under DETERMINISTIC exploration; anything
    else is taken to map observations to actions already."""
    if isinstance(policy, ProbabilisticActor):
        return plain_policy(policy)
    if not isinstance(policy, TensorDictModuleBase):
        return policy

    def call(obs: torch.Tensor) -> torch.Tensor:
        with set_exploration_type(ExplorationType.DETERMINISTIC):
            return policy(TensorDict({"observation": obs}, batch_size=obs.shape[:-1])).get("action")
    return call


def check_bypassable(env) -> InterfaceTransform:
    """The env's InterfaceTransform, if it is the only thing between the policy and ImpedanceEnv.

    run_grid_episode reproduces exactly one transform (the interface); any other transform appended
    to the env (make_env allows it) would change what env.rollout does and be silently skipped, so
    the evaluation refuses such an env rather than report rows from a different env."""
    if not isinstance(env.base_env, ImpedanceEnv):
        raise ValueError(f"the evaluation runs ImpedanceEnv._step directly, but the env wraps "
                         f"{type(env.base_env).__name__}; evaluate the env built by make_env")
    t = env.transform
    transforms = [t] if isinstance(t, InterfaceTransform) else list(t)
    extra = [x for x in transforms if not isinstance(x, InterfaceTransform)]
    if extra:
        raise ValueError(
            f"the evaluation bypasses env.rollout and reproduces only the InterfaceTransform, so it "
            f"would skip these transforms: {', '.join(type(x).__name__ for x in extra)}; evaluate "
            f"the env built by make_env without them (or run env.rollout yourself)")
    return interface_transform(env)


def grid_episode_steps(env, policy, seed: int, offset_m: np.ndarray | None, hook=None):
    """The decisions of one deterministic episode, one `parl.envs.impedance.Decision` each (its
    reward, terminated, truncated, sim_error and observation buffer), ending with the done one.
    `offset_m` None: the task draws the episode itself (drawn_episodes).

    `hook(k, observation, action)`, if given, is called before decision k is sent with the
    policy's input and output (torch tensors) and may return another action to execute instead
    (None keeps the policy's): for diagnostics that perturb or inspect a trained policy
    (parl.replay.probe). Raises ValueError for an env with transforms beyond the interface
    (check_bypassable). Runs under torch.no_grad(), which (thread-local) also holds for the caller
    while it has a step in hand: meant for inference only.

    Per decision it runs what env.step would, in numpy where TorchRL would build TensorDicts:
    the interface's map to physical units (InterfaceTransform.physical_action), the env's decision
    (ImpedanceEnv.decide) and the policy's flat input (ActionInterface.flat_observation)."""
    tf = check_bypassable(env)
    act = observation_policy(policy)
    base = env.base_env
    iface = base.interface
    layout = base.buffer_layout()
    env.set_seed(seed)
    max_steps = base.sim.max_ticks // base.interface.decision_steps + 2
    with torch.no_grad():
        reset = {} if offset_m is None else base.task.grid_episode(offset_m)
        o = tf._call(base._reset(**reset)).get("observation")
        for k in range(max_steps):
            action = act(o)
            if hook is not None:
                replaced = hook(k, o, action)
                action = action if replaced is None else replaced
            a = action.detach().cpu().numpy().astype(np.float32, copy=False)
            d = base.decide(tf.physical_action(a))
            yield d
            if d.done:
                return
            o = torch.from_numpy(iface.flat_observation({name: d.buffer[sl] for name, sl in layout.items()}))


def run_grid_episode(env, policy, seed: int, offset_m: np.ndarray | None) -> tuple[dict, float]:
    """One deterministic episode; returns its per-tick trajectory and its return. The trajectory's
    "sim_error" says whether the episode was stopped by the simulator's guards (torque limit held
    for 0.5 s, non-finite or unstable state: parl.sim.world), as a real robot's reflex would stop it.

    The same transitions as `env.rollout(..., break_when_any_done=True)` with the actor under
    DETERMINISTIC exploration (test_evaluation checks the rows are identical), driven through the
    env's and the interface's numpy halves directly (grid_episode_steps): EnvBase.step's spec
    checks and key shuffling plus the distribution module cost ~2.3 ms per decision, four times
    the physics of a 62.5 Hz decision, and an evaluation runs 27 episodes of up to 1250 decisions.
    Raises ValueError for an env with transforms beyond the interface.
    """
    rewards, d = [], None
    for d in grid_episode_steps(env, policy, seed, offset_m):
        rewards.append(d.reward)
    ret = float(torch.tensor(rewards, dtype=torch.float32).sum())
    traj = env.base_env.episode_trajectory()
    traj["sim_error"] = d.sim_error
    return traj, ret


def evaluate(env, policy, grid_mm, trials: int, seed: int, dt: float, episodes=None,
             on_episode=None) -> tuple[list[dict], list[dict]]:
    """Rows (one per episode: grid x/y in mm, trial, metrics, return) and their trajectories.
    `episodes`: indices k into grid_episodes to run, in that order (default: all); each episode
    is seeded and reset on its own, so a subset gives the same rows as the whole evaluation.
    `on_episode(done, total)`: called after each episode (a progress bar's evaluation count)."""
    every = grid_episodes(grid_mm, trials, seed)
    return evaluate_episodes(env, policy, every if episodes is None else [every[k] for k in episodes], dt, on_episode)


def evaluate_episodes(env, policy, episodes, dt: float, on_episode=None) -> tuple[list[dict], list[dict]]:
    """`evaluate` over a list of (episode seed, grid offset (x, y) mm or None, trial): grid_episodes'
    or drawn_episodes'. A drawn episode's grid_x_mm / grid_y_mm are the offset the task drew: the
    episode goal's x-y in the task frame."""
    rows, trajs = [], []
    act = observation_policy(policy)
    origin = np.asarray(env.base_env.task.frame_origin, dtype=float)
    for ep_seed, xy, trial in episodes:
        traj, ret = run_grid_episode(env, act, ep_seed, None if xy is None else np.array(xy) / 1000.0)
        if xy is None:
            xy = tuple(float(v) for v in 1000.0 * (np.asarray(traj["goal"], dtype=float)[:2] - origin[:2]))
        gx, gy = xy
        m = episode_metrics(traj, traj["goal"], traj["success"], dt=dt, success_time=traj["success_time"])
        m["success"] = int(m["success"])   # 0/1 in the CSV, like train.csv
        rows.append({"grid_x_mm": gx, "grid_y_mm": gy, "trial": trial, **m, "return": ret,
                     "sim_error": int(traj["sim_error"])})
        trajs.append(traj)
        if on_episode is not None:
            on_episode(len(rows), len(episodes))
    return rows, trajs


def pack_trajectories(trajs: list[dict], rows: list[dict], every: int) -> dict[str, np.ndarray]:
    """Concatenate episodes, decimated by `every` ticks, float32, with an episode index: compact npz."""
    keys = ("t", "pos", "vel", "force", "tau")
    out = {k: np.concatenate([tr[k][::every] for tr in trajs]).astype(np.float32) for k in keys}
    out["episode"] = np.concatenate([np.full(len(tr["t"][::every]), i, dtype=np.int32) for i, tr in enumerate(trajs)])
    out["goal"] = np.stack([tr["goal"] for tr in trajs]).astype(np.float32)
    out["grid_mm"] = np.array([[r["grid_x_mm"], r["grid_y_mm"]] for r in rows], dtype=np.float32)
    out["success"] = np.array([r["success"] for r in rows], dtype=bool)
    return out
