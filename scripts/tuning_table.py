"""Rank the configurations of a learner search (experiment=tuning_equal_decisions) per method.

    python scripts/tuning_table.py outputs/multirun/tuning_equal_decisions [--csv out.csv] [--md out.md]

A configuration's score is parl's checkpoint rule (parl.evaluation.selection.checkpoint_score)
applied to its evaluations taken together: the mean success rate over all its evaluation
episodes, then the lower mean final distance. Averaging over the run's evaluations (not only the
last) rewards learning early as well as learning at all. Prints one table per method, best first,
and the chosen values; unfinished runs are listed but not ranked.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from parl.evaluation.selection import checkpoint_score
from parl.report.load import find_run_dirs, label, load_run, method_sort_key
from parl.report.statistics import _md, _num

SWEPT = ("alpha_init", "lr")   # the learner fields the search varies (algo.<name>)


def config_row(run) -> dict:
    algo = run.config.get("algo", {})
    ev = run.eval
    steps = np.unique(ev["physics_step"]) if len(ev["physics_step"]) else np.array([])
    summary = run.path / "summary.json"
    info = json.loads(summary.read_text()) if summary.exists() else {}
    finished = bool(info.get("finished", False))
    row = {"method": run.action, "label": label(run.action), "seed": run.seed,
           **{k: float(algo[k]) for k in SWEPT}, "warmup_fraction": algo.get("warmup_fraction"),
           "evaluations": int(steps.size), "finished": finished,
           "mean_success": float(np.mean(ev["success"] > 0.5)) if steps.size else np.nan,
           "mean_final_distance_mm": 1000 * float(np.mean(ev["final_distance"])) if steps.size else np.nan}
    for i, s in enumerate(steps):
        m = ev["physics_step"] == s
        dec = int(np.nanmax(ev["decision_step"][m])) if "decision_step" in ev else int(s)
        row[f"success@{dec}"] = float(np.mean(ev["success"][m] > 0.5))
    tr = run.train
    row["train_mean_return_last_10"] = float(np.mean(tr["return"][-10:])) if len(tr["return"]) else np.nan
    row["wall_time_s"] = info.get("wall_time_s", np.nan)
    row["commit"] = str(info.get("versions", {}).get("parl_git_commit", ""))[:7]
    row["run_dir"] = run.path.name
    return row


def table(paths) -> pd.DataFrame:
    rows = [config_row(load_run(p)) for p in find_run_dirs(paths)]
    if not rows:
        sys.exit(f"no run dirs under {', '.join(map(str, paths))}")
    df = pd.DataFrame(rows)
    df["score"] = [checkpoint_score(s, d) if f else (-np.inf, -np.inf)
                   for s, d, f in zip(df.mean_success, df.mean_final_distance_mm, df.finished)]
    df["_key"] = df.method.map(method_sort_key)
    df = df.sort_values(["_key", "score"], ascending=[True, False], kind="stable").drop(columns="_key")
    df["rank"] = df.groupby("method").cumcount() + 1
    return df


def chosen(df: pd.DataFrame) -> dict[str, dict[str, float]]:
    best = df[df.finished].groupby("method", sort=False).head(1)
    return {r.method: {k: float(getattr(r, k)) for k in SWEPT} for r in best.itertuples()}


def to_markdown(df: pd.DataFrame) -> str:
    cols = [c for c in df.columns if c not in ("score", "label", "seed", "warmup_fraction", "run_dir")]
    out = []
    for method, g in df.groupby("method", sort=False):
        out.append(f"### {label(method)} (seed {int(g.seed.iloc[0])}, warm-up fraction {g.warmup_fraction.iloc[0]})\n")
        g = g[cols].drop(columns="method").dropna(axis=1, how="all")
        out.append(_md(list(g.columns), [[_num(v, ".4g") if isinstance(v, float) else v for v in r]
                                         for r in g.itertuples(index=False)]))
        out.append("")
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("paths", nargs="+", type=Path)
    ap.add_argument("--csv", type=Path)
    ap.add_argument("--md", type=Path)
    args = ap.parse_args(argv)
    df = table(args.paths)
    md = to_markdown(df)
    print(md)
    print("chosen:", json.dumps(chosen(df)))
    if args.csv:
        df.drop(columns="score").to_csv(args.csv, index=False)
    if args.md:
        args.md.write_text(md + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
