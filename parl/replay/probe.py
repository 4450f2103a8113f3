"""One evaluation grid episode of a trained policy with a hook at every decision, for diagnostics
that change or inspect the policy's actions (scripts/success_incentive.py, scripts/critic_slice.py).
With no hook it replays the evaluation episode of that seed and hole offset
(parl.rollout.grid.grid_episode_steps, the evaluation's own loop)."""
from __future__ import annotations

import numpy as np

from parl.rollout.grid import grid_episode_steps


def probe_rollout(rp, seed: int, offset_mm, hook=None) -> tuple[np.ndarray, bool]:
    """Run one episode of the run policy `rp` (parl.training.checkpoint.load_run_policy) with the
    hole at `offset_mm` (x, y, mm) and `hook(k, observation, action) -> action or None`; returns the
    per-decision rewards and whether the episode ended in success."""
    rewards, d = [], None
    for d in grid_episode_steps(rp.env, rp.learner.deterministic_policy(), seed,
                                np.asarray(offset_mm, float) / 1000.0, hook):
        rewards.append(float(np.float32(d.reward)))   # float32, as the env's reward entry
    return np.array(rewards), d.terminated
