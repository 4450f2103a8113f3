"""The lean evaluation episode (parl.rollout.grid.run_grid_episode) must produce exactly the
transitions of TorchRL's own path: env.rollout with the actor under DETERMINISTIC exploration."""
import numpy as np
import pytest
import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type

from parl.agents.sac import make_actor_critic
from parl.envs.factory import make_env
from parl.rollout.grid import evaluate, grid_episodes, observation_policy, run_grid_episode
from parl.interfaces import INTERFACES
from parl.tasks.peg_in_hole import TaskConfig


def rollout_episode(env, actor, seed, hole):
    base = env.base_env
    env.set_seed(seed)
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        td = env.rollout(10_000, actor, tensordict=env.reset(hole_offset=hole), auto_reset=False,
                         break_when_any_done=True)
    return base.episode_trajectory(), float(td["next", "reward"].sum()), td


@pytest.mark.parametrize("action", sorted(INTERFACES))   # every registered interface
def test_lean_episode_equals_rollout(action):
    torch.manual_seed(3)
    env = make_env(action=action, task=TaskConfig(timeout=4.0), seed=0)
    actor, _ = make_actor_critic(env)
    with torch.no_grad():   # a non-trivial policy: the untrained one barely moves
        for p in actor.parameters():
            p.mul_(3.0)
    hole = np.array([0.02, -0.01])
    tr_ref, ret_ref, td = rollout_episode(env, actor, 7, hole)
    tr, ret = run_grid_episode(env, actor, 7, hole)
    assert len(tr["t"]) == len(tr_ref["t"]) > 0
    for k in ("pos", "vel", "force", "tau", "goal"):
        np.testing.assert_array_equal(tr[k], tr_ref[k], err_msg=k)
    assert ret == ret_ref
    assert tr["success"] == tr_ref["success"]
    assert tr["sim_error"] == bool(td["next", "sim_error"][-1])   # the guard flag of the last step
    # the episode really ran under the policy: the tip moved
    assert np.linalg.norm(tr["pos"][-1] - tr["pos"][0]) > 1e-4


def test_observation_policy_matches_actor():
    env = make_env(action="tcp_vel", seed=0)
    actor, _ = make_actor_critic(env)
    obs = torch.randn(64, env.observation_spec["observation"].shape[-1]) * 3
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        ref = actor(env.fake_tensordict().expand(64).clone().set("observation", obs))["action"]
        got = observation_policy(actor)(obs)
    torch.testing.assert_close(got, ref, rtol=0, atol=0)


def test_evaluation_refuses_transforms_it_would_skip():
    """The lean episode reproduces only the InterfaceTransform: an appended transform must not be
    silently skipped (the rows would then come from a different env than env.rollout's)."""
    from torchrl.envs import DoubleToFloat, StepCounter

    env = make_env(action="tcp_vel", task=TaskConfig(timeout=0.3, success_hold=0.1), seed=0)
    actor, _ = make_actor_critic(env)
    run_grid_episode(env, actor, 0, np.zeros(2))          # the plain make_env env is accepted
    env.append_transform(StepCounter())
    env.append_transform(DoubleToFloat())
    with pytest.raises(ValueError, match="StepCounter, DoubleToFloat"):
        run_grid_episode(env, actor, 0, np.zeros(2))
    with pytest.raises(ValueError, match="StepCounter"):
        evaluate(env, actor, [0.0], trials=1, seed=0, dt=0.001)


def test_grid_episodes_order_seeds_and_trials():
    """Episode k of an evaluation uses seed + k; the trials of one grid position are consecutive,
    and positions run x-major as in the rows evaluate writes (the replay tools rely on this)."""
    eps = grid_episodes([-1.0, 0.0, 1.0], trials=3, seed=100)
    assert len(eps) == 27
    assert [s for s, _, _ in eps] == list(range(100, 127))
    assert [t for _, _, t in eps[:6]] == [0, 1, 2, 0, 1, 2]
    assert [xy for _, xy, _ in eps[:4]] == [(-1.0, -1.0)] * 3 + [(-1.0, 0.0)]
    assert eps[-1] == (126, (1.0, 1.0), 2)
