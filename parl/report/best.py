"""Which run of a sweep holds a method's best policy: the seed whose best checkpoint wins by
parl.evaluation.selection (the rule the training loop uses for best.pt), ties to the lower seed."""
from __future__ import annotations

from pathlib import Path

from parl.evaluation.selection import select_best_run
from parl.report.summary import best_checkpoint
from parl.report.load import ReportError, find_run_dirs, load_run


def best_run_dir(paths, action: str) -> tuple[Path, dict]:
    """(run dir, its best checkpoint's aggregate metrics) of `action` among the runs under paths."""
    runs = [r for r in map(load_run, find_run_dirs(paths)) if r.action == action]
    picked = select_best_run([(r.seed, b, (r, b)) for r in runs if (b := best_checkpoint(r)) is not None])
    if picked is None:
        raise ReportError(f"no evaluated {action} run under {', '.join(map(str, paths))}")
    run, best = picked
    return run.path, best
