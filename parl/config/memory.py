"""What the learner and its replay buffer take in memory (an upper estimate), checked against
this machine's before anything is allocated."""
from __future__ import annotations

import os

from parl.config.learner_budget import updates_per_batch
from parl.config_fields import ConfigError


# What the learner keeps in memory, in float32 values per network parameter: the actor's weights,
# gradients and two Adam moments (4), the twin critics' (4 each) and their targets (1 each).
ACTOR_COPIES, CRITIC_COPIES = 4, 10


# Per-sample values of one update's activations (forward and backward through actor and critics).
ACTIVATION_COPIES = 6


# The observation size used for the bound: more than any interface's (VICES: 27).
OBS_DIM_BOUND = 64


def _mlp_params(sizes) -> int:
    return sum((a + 1) * b for a, b in zip(sizes[:-1], sizes[1:]))


def learner_bytes(a, iface) -> int:
    """An estimate (from above) of the memory the learner and the replay buffer of the `algo` group
    `a` take: parameters with their copies, one update's activations, the buffer's float32 transitions."""
    hidden = [int(h) for h in a.hidden_sizes]
    act = int(iface.action_dim)
    actor = _mlp_params([OBS_DIM_BOUND, *hidden, 2 * act])
    critic = _mlp_params([OBS_DIM_BOUND + act, *hidden, 1])
    values = ACTOR_COPIES * actor + CRITIC_COPIES * critic
    values += ACTIVATION_COPIES * int(a.batch_size) * max(1, updates_per_batch(a)) * sum(hidden)
    values += int(a.buffer_size) * (2 * OBS_DIM_BOUND + act + 3)
    return 4 * values


def machine_bytes() -> int:
    """This machine's physical memory (0 when the OS does not say)."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE")) * int(os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return 0


def check_memory(a, iface) -> None:
    """Networks, batches and the replay buffer fit in this machine's memory (checked before any of
    it is allocated, or anything written: [10^6, 10^6] hidden units asked torch for terabytes)."""
    need, have = learner_bytes(a, iface), machine_bytes()
    if have and need > have:
        raise ConfigError(f"algo.hidden_sizes={list(a.hidden_sizes)}, algo.batch_size={a.batch_size}, "
                          f"algo.buffer_size={a.buffer_size}: the learner and its replay buffer need ~{need / 2**30:,.1f} "
                          f"GiB, more than this machine's {have / 2**30:,.1f} GiB of memory; allowed: sizes that fit")
