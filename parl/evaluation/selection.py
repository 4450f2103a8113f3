"""The one rule that picks the best checkpoint, used by the training loop (best.pt), the metrics
(select_best_checkpoint over eval.csv rows) and the report (best checkpoint per seed, best seed
per method).

An evaluation's score is (success rate, -mean final distance), compared lexicographically: the
higher success rate wins; equal rates go to the lower mean final distance; an exact tie keeps the
earlier checkpoint (the loop replaces best.pt only on a strictly better score), and across runs the
lower seed.
"""
from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np


def checkpoint_score(success_rate: float, final_distance: float) -> tuple[float, float]:
    """Sort key of one evaluation: higher is better."""
    return (float(success_rate), -float(final_distance))


def is_better(score, best) -> bool:
    """True if `score` beats `best` (None: nothing yet). Ties are not better: the earlier one stays."""
    return best is None or tuple(score) > tuple(best)


def rows_score(rows: list[Mapping[str, Any]]) -> tuple[float, float]:
    """checkpoint_score of one evaluation's per-episode rows (means over all its episodes)."""
    return checkpoint_score(np.mean([float(bool(r["success"])) for r in rows]),
                            np.mean([float(r["final_distance"]) for r in rows]))


def select_best_checkpoint(eval_rows: Iterable[Mapping[str, Any]]) -> int:
    """Step of the best checkpoint among per-episode evaluation rows.

    eval_rows: one row per evaluation episode with 'step' (physics step of the checkpoint),
    'success' and 'final_distance' (m). Best: checkpoint_score, ties to the earlier step.
    """
    groups: dict[int, list[Mapping[str, Any]]] = {}
    for i, r in enumerate(eval_rows):
        for k in ("step", "success", "final_distance"):
            if k not in r:
                raise ValueError(f"eval_rows[{i}] is missing {k!r}")
        groups.setdefault(int(r["step"]), []).append(r)
    if not groups:
        raise ValueError("eval_rows must contain at least one row")
    best = None
    for step in sorted(groups):   # ascending: a tie keeps the earlier step
        score = rows_score(groups[step])
        if is_better(score, best and best[0]):
            best = (score, step)
    return best[1]


def select_best_run(candidates):
    """Best of several runs' best checkpoints: candidates are (seed, aggregate metrics, item);
    returns the item of the highest checkpoint_score, ties to the lower seed. None if empty."""
    best = None
    for seed, agg, item in sorted(candidates, key=lambda c: c[0]):
        score = checkpoint_score(agg["success_rate"], agg["final_distance"])
        if is_better(score, best and best[0]):
            best = (score, item)
    return None if best is None else best[1]
