"""algo.success_value: the learner's value of a success (parl.training.success_value). The point of
the absorbing reading is an incentive: under the literal one (terminal, value 0) the baselines'
discount makes hovering near the hole worth more than inserting; these tests show that with the
task's own reward function and the methods' own discounts, and that the absorbing reading removes it."""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf
from tensordict import TensorDict

from parl.tasks.peg_in_hole import TaskConfig, reward
from parl.training.loop import RB_KEYS, Training, make_replay_buffer
from parl.training.success_value import absorbing_credit, learner_reward
from parl.training.timing import LoopTimer

TASK = TaskConfig()
BASELINE_GAMMA, APF_GAMMA = 0.995, 0.6          # conf/tuned/<action>/base.yaml
BASELINE_HOLD = int(round(TASK.success_hold / 0.016))   # decisions of the 2 s hold at 62.5 Hz: 125


def test_terminal_leaves_rewards_and_absorbing_credits_only_successes():
    r = torch.tensor([[3.0], [9.0 + 60.0], [5.0]])
    success = torch.tensor([[False], [True], [False]])
    before = r.clone()
    assert torch.equal(learner_reward(r, success, 0.995, 60.0, "terminal"), r)
    out = learner_reward(r, success, 0.995, 60.0, "absorbing")
    assert torch.equal(r, before)                                    # not modified in place
    assert torch.equal(out[[0, 2]], r[[0, 2]])
    assert out[1].item() == pytest.approx(69.0 + 0.995 / 0.005 * 9.0)   # r + gamma/(1-gamma) * dense
    with pytest.raises(ValueError, match="algo.success_value"):
        learner_reward(r, success, 0.995, 60.0, "bogus")
    with pytest.raises(ValueError, match="reward_at_rest.*allowed: dense, none"):
        learner_reward(r, success, 0.995, 60.0, "absorbing", "forever")
    with pytest.raises(ValueError, match="algo.gamma"):
        absorbing_credit(1.0)


def test_an_end_without_success_is_terminal_under_both_readings():
    """Surface following ends an episode at a force abort (terminated, no success): its reward
    stays the env's. Crediting it as an absorbing success turned a -1.5 into -12,000 at gamma 0.995."""
    abort = torch.tensor([[-1.5]])
    for mode in ("absorbing", "terminal"):
        assert torch.equal(learner_reward(abort, torch.tensor([[False]]), 0.995, 60.0, mode), abort)


def test_a_task_whose_rest_pays_nothing_reads_absorbing_as_terminal():
    """Surface following's reward is a potential and progress difference: a probe resting where it
    succeeded earns nothing, so the absorbing credit is 0 there and the readings coincide."""
    from parl.tasks.peg_in_hole.task import PegInHoleTask
    from parl.tasks.surface_following.task import SurfaceFollowingTask
    assert (PegInHoleTask.reward_at_rest, SurfaceFollowingTask.reward_at_rest) == ("dense", "none")
    r, success = torch.tensor([[0.4 + 60.0], [0.2]]), torch.tensor([[True], [False]])
    assert torch.equal(learner_reward(r, success, 0.995, 60.0, "absorbing", "none"), r)


def value_of_hover(d_hover: float, gamma: float) -> float:
    """Staying at distance d_hover until the timeout, which the learner bootstraps (truncation): forever."""
    return reward(d_hover, False, TASK) / (1.0 - gamma)


def value_of_success(d_success: float, gamma: float, hold: int, mode: str) -> float:
    """The hold at d_success (hold decisions, the last one the success), then the end of the episode."""
    rs = torch.tensor([[reward(d_success, k == hold - 1, TASK)] for k in range(hold)])
    success = torch.zeros(hold, 1, dtype=torch.bool)
    success[-1] = True
    rs = learner_reward(rs, success, gamma, TASK.success_bonus, mode)[:, 0].numpy()
    return float(np.sum(rs * gamma ** np.arange(hold)))


def test_literal_reading_makes_hovering_beat_inserting_for_the_baselines():
    # The flaw this option exists for: 5 mm short of the goal pays more than inserting to 3 mm.
    hover, success = value_of_hover(0.005, BASELINE_GAMMA), value_of_success(0.003, BASELINE_GAMMA, BASELINE_HOLD, "terminal")
    assert success < 0.6 * hover, (success, hover)
    # PA-RL's short horizon does not see it: success is worth more than hovering either way.
    for mode in ("terminal", "absorbing"):
        assert value_of_success(0.003, APF_GAMMA, 1, mode) > 2 * value_of_hover(0.005, APF_GAMMA)


@pytest.mark.parametrize("gamma,hold", [(BASELINE_GAMMA, BASELINE_HOLD), (APF_GAMMA, 1), (0.99, 50), (0.0, 1)])
def test_absorbing_success_is_never_worth_less_than_hovering_farther_away(gamma, hold):
    ds = np.linspace(0.0, TASK.success_depth_tol, 7)
    for d_s in ds:
        for d_h in np.linspace(d_s, 0.1, 25):
            assert value_of_success(d_s, gamma, hold, "absorbing") > value_of_hover(d_h, gamma) - 1e-9


def test_training_stores_the_learners_reward_and_keeps_the_envs():
    """Training.learn writes the credited reward into the replay buffer, at the success only (the
    last transition ends its episode without one: terminated, the reward the env's); the collected
    batch (whose episode returns train.csv reports) keeps the env's reward."""
    gamma, n = 0.995, 4
    r = torch.tensor([[1.0], [2.0], [8.0 + TASK.success_bonus], [0.5]])
    term = torch.tensor([[False], [False], [True], [True]])
    success = torch.tensor([[False], [False], [True], [False]])
    batch = TensorDict({"observation": torch.zeros(n, 3), "action": torch.zeros(n, 2),
                        "next": TensorDict({"observation": torch.zeros(n, 3), "reward": r.clone(), "success": success,
                                            "done": term.clone(), "terminated": term.clone()}, [n])}, [n])
    algo = OmegaConf.create({"gamma": gamma, "buffer_size": 16, "batch_size": 2, "utd_ratio": 1.0,
                             "frames_per_batch": n})
    stub = SimpleNamespace(st=SimpleNamespace(decisions=0), timer=LoopTimer(), warm=10 ** 9, batch_size=2,
                           rb=make_replay_buffer(algo, torch.device("cpu")), gamma=gamma,
                           success_bonus=TASK.success_bonus, success_value="absorbing", reward_at_rest="dense")
    Training.learn(stub, batch)
    stored = stub.rb[:n]
    assert set(RB_KEYS) <= set(stored.keys(include_nested=True))
    assert torch.equal(batch["next", "reward"], r)
    expect = r.clone()
    expect[2] += gamma / (1 - gamma) * 8.0
    assert torch.allclose(stored["next", "reward"], expect)
    assert math.isclose(float(stored["next", "reward"][2]), 8.0 + 60.0 + 199.0 * 8.0, rel_tol=1e-6)
