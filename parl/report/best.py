"""Which run of a sweep holds a method's best policy: the seed whose best checkpoint has the
highest evaluation success, then the lower mean final distance (the criterion the training loop
uses for best.pt, applied across seeds)."""
from __future__ import annotations

from pathlib import Path

from parl.report.figures import best_checkpoint
from parl.report.load import ReportError, find_run_dirs, load_run


def best_run_dir(paths, action: str) -> tuple[Path, dict]:
    """(run dir, its best checkpoint's aggregate metrics) of `action` among the runs under paths."""
    runs = [r for r in map(load_run, find_run_dirs(paths)) if r.action == action]
    scored = [(b["success_rate"], -b["final_distance"], -r.seed, r, b)
              for r in runs if (b := best_checkpoint(r)) is not None]
    if not scored:
        raise ReportError(f"no evaluated {action} run under {', '.join(map(str, paths))}")
    *_, run, best = max(scored, key=lambda t: t[:3])
    return run.path, best
