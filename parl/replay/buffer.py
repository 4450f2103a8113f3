"""A checkpoint's replay buffer as numpy columns in time order, split into episodes.

checkpoint.pt stores TorchRL's LazyTensorStorage as a ring: `_storage` holds a flat dict of
tensors ("observation", "action", "next.reward", "next.done", "next.terminated", ...), `_len`
how many rows are filled, and the writer's `_cursor` the row written next, i.e. the oldest
transition once the ring has wrapped.
"""
from __future__ import annotations

import numpy as np


class ReplayColumns:
    """The filled rows of a checkpoint's replay buffer, oldest first."""

    def __init__(self, ck: dict):
        try:
            storage = ck["replay_buffer"]["_storage"]
            self._data, self.n = storage["_storage"], int(storage["_len"])
            cursor = int(ck["replay_buffer"]["_writer"].get("_cursor", 0))
        except (KeyError, TypeError) as e:
            raise ValueError(f"the checkpoint holds no replay buffer of parl's layout (missing {e})") from None
        self._order = np.r_[cursor % max(self.n, 1):self.n, 0:cursor % max(self.n, 1)]

    def __contains__(self, key: str) -> bool:
        return key in self._data

    def __call__(self, key: str):
        """The column `key` as a (n, width) tensor in time order."""
        return self._data[key][:self.n].reshape(self.n, -1)[self._order]

    def flag(self, key: str) -> np.ndarray:
        """A one-wide column (a reward or a done flag) as a 1-D numpy array."""
        return self(key).numpy()[:, 0]


def episode_spans(done: np.ndarray) -> list[tuple[int, int]]:
    """[(first, last)] row of each episode that ended in the buffer (`done` in time order). The
    oldest one may have begun before the buffer's first row; rows after the last done belong to
    an episode still running and are left out. The training loop resets its env after every
    evaluation (parl.training.loop: a resumed run then repeats the same trajectory) and a resumed
    run begins a new episode, both without a done on the row before: the cut episode and the next
    read as one longer one here (the cut row's TD target bootstraps, as at a truncation)."""
    ends = np.nonzero(done)[0]
    starts = np.r_[0, ends[:-1] + 1]
    return list(zip(starts.tolist(), ends.tolist()))
