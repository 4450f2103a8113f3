"""The per-run bookkeeping table of a report: budget actually run, decisions, gradient steps,
wall clock and the code version, from each run's summary.json (written when training ends)."""
from __future__ import annotations

import json

from parl.report.load import Run, label


def _summary(run: Run) -> dict | None:
    try:
        return json.loads((run.path / "summary.json").read_text())
    except (OSError, ValueError):
        return None


def runs_table(groups: dict[str, list[Run]]) -> str:
    head = ["Method", "Seed", "Physics steps", "Decisions", "Gradient steps", "Wall clock (s)", "Code", "Run dir"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for a, runs in groups.items():
        for r in sorted(runs, key=lambda r: r.seed):
            s = _summary(r)
            if s is None:
                cells = [f"{r.last_step:,} (running or interrupted)", "-", "-", "-", "-"]
            else:
                commit = (s.get("versions") or {}).get("parl_git_commit") or "not recorded"
                cells = [f"{int(s['physics_steps']):,}", f"{int(s['decisions']):,}", f"{int(s['updates']):,}",
                         f"{float(s['wall_time_s']):,.0f}" + (" (interrupted)" if s.get("interrupted") else ""),
                         f"`{commit[:12]}`" if commit != "not recorded" else commit]
            lines.append("| " + " | ".join([label(a), str(r.seed), *cells, f"`{r.path}`"]) + " |")
    return "\n".join(lines) + "\n"
