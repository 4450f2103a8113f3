"""What the learner takes a success to be worth once it has ended the episode (`algo.success_value`).

The task ends an episode at success (the paper's task: the tip held at the goal for 2 s), and its
per-decision reward 10 (1 - tanh(45 d)) is positive everywhere. Read literally, the end is a
terminal state of value 0: succeeding then forfeits the dense reward the agent would have kept collecting by staying near
the goal, and for a long discount horizon that loss outweighs the one-off bonus. With the
baselines' gamma 0.995 per 16 ms decision, hovering 5 mm from the goal is worth
7.8 / (1 - gamma) ~ 1,550, succeeding at 3 mm after the 2 s hold ~ 830: the optimal policy of
that MDP avoids success. PA-RL's gamma 0.6 per 2 s decision does not see it (hover ~ 19, success
~ 69). A comparison of action interfaces must not hand one of them a task whose optimum is to
fail (docs/design.md, "Success value", has the runs where this happened).

* ``absorbing`` (default): the success state is absorbing, the world goes on with the tool where
  it succeeded, paying the dense reward of the state it ended in at every decision forever. The
  learner's reward of a terminated transition becomes
  ``r + gamma / (1 - gamma) * (r - success_bonus)``
  (``r - success_bonus`` is that state's dense reward), so its TD target
  ``r + gamma (1 - terminated) V(s')`` equals ``r + gamma V_absorbing``. Success is then never worth
  less than staying where it happened, and the optimum of the task is to succeed. Only what the
  replay buffer stores changes: the env's rewards, train.csv's returns and the evaluation stay
  the paper's.
* ``terminal``: the literal reading, value 0 after success (the first equal-time runs).

Only a success is credited: a task may end an episode otherwise (surface following's force
abort), and such an end is terminal, value 0, under both readings. Crediting it as if it were an
absorbing success (the code before this rule: `terminated` was taken for success) added
gamma / (1 - gamma) (r - success_bonus) to every abort, -12,000 at VICES's gamma 0.995, which no
interface can learn through. And what resting in the success state pays is the task's
(``Task.reward_at_rest``): the paper task's reward is a function of where the tip is, so resting pays the
success decision's dense reward again ("dense"); surface following's pays what a decision
changes (the approach potential, the path covered), so resting pays nothing ("none"), and there
the two readings are the same MDP.
"""
from __future__ import annotations

import torch

from parl.agents.sac_config import SUCCESS_VALUES  # noqa: E402 - declared with the learner field
from parl.tasks.base import REWARDS_AT_REST  # declared with the task field


def absorbing_credit(gamma: float) -> float:
    """The factor gamma / (1 - gamma): discounted decisions in the absorbing state after success."""
    if not (0.0 <= gamma < 1.0):
        raise ValueError(f"algo.gamma={gamma}: allowed range [0, 1)")
    return gamma / (1.0 - gamma)


def learner_reward(reward: torch.Tensor, success: torch.Tensor, gamma: float, success_bonus: float,
                   mode: str, reward_at_rest: str = "dense") -> torch.Tensor:
    """The reward the learner trains on (a new tensor; `reward` is left as it is). `success`
    marks the decisions that ended in success (the env's success flag, not `terminated`);
    reward_at_rest: what resting where the tool succeeded pays per decision (Task.reward_at_rest)."""
    if mode not in SUCCESS_VALUES:
        raise ValueError(f"algo.success_value={mode!r}: allowed: {', '.join(SUCCESS_VALUES)}")
    if reward_at_rest not in REWARDS_AT_REST:
        raise ValueError(f"reward_at_rest={reward_at_rest!r}: allowed: {', '.join(REWARDS_AT_REST)}")
    if mode == "terminal" or reward_at_rest == "none":
        return reward.clone()
    dense = reward - success_bonus
    return reward + success.to(reward.dtype) * absorbing_credit(gamma) * dense
