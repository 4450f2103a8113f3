"""The first small-budget comparison on task=surface_following as one CSV row per run: the last
evaluation's means (eval.csv) and the training episodes (train.csv) of every run dir under the
sweep dirs given.

    python docs/results/surface_following/surface_following_table.py outputs/multirun/surface_following_small [...] --out runs.csv
"""
from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

EVAL_MEANS = ("success", "path_progress", "band_path_fraction", "band_time_fraction", "peak_force", "final_distance")


def run_row(run: Path) -> dict:
    summary = json.loads((run / "summary.json").read_text())
    with open(run / "eval.csv") as f:
        rows = list(csv.DictReader(f))
    last = max(int(r["physics_step"]) for r in rows)
    ev = [r for r in rows if int(r["physics_step"]) == last]
    with open(run / "train.csv") as f:
        train = list(csv.DictReader(f))
    out = {"action": summary["action"], "seed": summary["seed"], "physics_steps": summary["physics_steps"],
           "decisions": summary["decisions"], "gradient_steps": summary["updates"], "eval_step": last,
           "eval_episodes": len(ev)}
    out.update({f"eval_{k}": float(np.mean([float(r[k]) for r in ev])) for k in EVAL_MEANS})
    out["eval_max_peak_force"] = max(float(r["peak_force"]) for r in ev)
    abort = float(OmegaConf.load(run / "config.yaml").env.task.force_abort)
    out["eval_over_abort"] = sum(float(r["peak_force_true"]) > abort for r in ev)   # noise-free peak above force_abort
    steps = sorted({int(r["physics_step"]) for r in rows})
    out["eval_success_by_step"] = ";".join(
        f"{s}:{np.mean([int(r['success']) for r in rows if int(r['physics_step']) == s]):.3f}" for s in steps)
    out["train_episodes"] = len(train)
    out["train_successes"] = sum(int(r["success"]) for r in train)
    out["wall_time_s"] = summary["wall_time_s"]
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("sweeps", nargs="+", type=Path)
    ap.add_argument("--out", type=Path, required=True)
    a = ap.parse_args(argv)
    rows = [run_row(r.parent) for s in a.sweeps for r in sorted(s.glob("*/summary.json"))]
    if not rows:
        raise SystemExit(f"no finished runs (summary.json) under {[str(s) for s in a.sweeps]}")
    with open(a.out, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        for r in rows:
            w.writerow({k: f"{v:.4g}" if isinstance(v, float) else v for k, v in r.items()})
    print(a.out.read_text())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
