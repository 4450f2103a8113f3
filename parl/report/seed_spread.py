"""`python -m parl.report.seed_spread REFERENCE CANDIDATE [--out FILE.md] [--figure FILE.png]`: does a changed learner
(issue #16: `algo.matmul_precision=bf16`) learn like the reference one, within the seed spread?

REFERENCE and CANDIDATE are run or sweep dirs (e.g. the fp32 equal-time sweep and a bf16 sweep of
the same preset). Per method found in both, each run's evaluation success curve is put on the
physics-step grid all of them cover (evenly spaced, linear between checkpoints). The reference
seeds' own spread is their leave-one-out deviation: the mean absolute difference, over the grid,
between one seed's curve and the mean curve of the other reference seeds. A candidate run's
deviation is the same distance to the mean curve of all reference seeds. A candidate run counts
as "within the seed spread" when its deviation is at most the largest reference deviation, i.e.
it is no further from the reference seeds than one of them is from the others. Needs at least two
reference seeds per method. Best-checkpoint success and final distance are listed beside it. Runs
whose last checkpoint falls short of 95 % of the longest run of their method (stopped or still
running) are listed as left out rather than allowed to shorten everyone's grid.

Exit status 2 with a message when a dir holds no run, or when no method has two reference seeds.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from parl.report.figures import _steps_axis, color, save
from parl.report.load import ReportError, label, load, method_sort_key
from parl.report.statistics import curve_grid, interpolate_onto, run_checkpoints

DEFAULT_POINTS = 41
FULL_LENGTH = 0.95   # a run whose last checkpoint is short of 95 % of its method's longest is left out


def success_curves(runs, grid_points: int = DEFAULT_POINTS):
    """(grid, [success curve in % per run], [checkpoints per run]) over the physics-step range every
    run with a checkpoint covers; runs without one get None."""
    ck = [run_checkpoints(r) for r in runs]
    ranges = [(c["physics_step"].min(), c["physics_step"].max()) for c in ck if len(c)]
    if not ranges:
        return np.zeros(0), [None] * len(runs), ck
    grid = curve_grid(ranges, grid_points)
    curves = [100 * interpolate_onto(c["physics_step"], c["success_rate"], grid) if len(c) else None for c in ck]
    return grid, curves, ck


def full_length_curves(reference, candidate, grid_points: int = DEFAULT_POINTS):
    """The runs of one method that reach FULL_LENGTH of its longest run, their roles, success curves
    on their shared grid and checkpoints; and the (run, role, last physics step) of those left out."""
    runs = list(reference) + list(candidate)
    roles = ["reference"] * len(reference) + ["candidate"] * len(candidate)
    last = [float(np.max(r.eval["physics_step"])) if len(r.eval["physics_step"]) else 0.0 for r in runs]
    full = [x >= FULL_LENGTH * max(last) for x in last]
    dropped = [(r, role, x) for r, role, x, f in zip(runs, roles, last, full) if not f]
    runs, roles = [r for r, f in zip(runs, full) if f], [x for x, f in zip(roles, full) if f]
    grid, curves, ck = success_curves(runs, grid_points)
    return runs, roles, grid, curves, ck, dropped


def compare_method(reference, candidate, grid_points: int = DEFAULT_POINTS) -> pd.DataFrame:
    """One row per run of one method: its role, deviation, the spread bound and the verdict."""
    runs, roles, grid, curves, ck, dropped = full_length_curves(reference, candidate, grid_points)
    ref = [i for i, role in enumerate(roles) if role == "reference" and curves[i] is not None]
    if len(ref) < 2 or not grid.size:
        return pd.DataFrame()
    rows = [{"method": r.action, "label": label(r.action), "role": role, "seed": r.seed, "dropped": True,
             "last_physics_step": int(x), "run_dir": str(r.path)} for r, role, x in dropped]
    ref_mean = np.mean([curves[i] for i in ref], axis=0)

    def deviation(i: int) -> float:
        others = [curves[j] for j in ref if j != i]      # a reference seed: leave itself out
        return float(np.mean(np.abs(curves[i] - np.mean(others, axis=0))))

    bound = max(deviation(i) for i in ref)
    for i, (r, role) in enumerate(zip(runs, roles)):
        if curves[i] is None:
            continue
        c = ck[i]
        best = c[c["is_best"]].iloc[0]
        dev = deviation(i)
        rows.append({
            "method": r.action, "label": label(r.action), "role": role, "seed": r.seed, "dropped": False,
            "grid_from": float(grid[0]), "grid_to": float(grid[-1]), "n_points": int(grid.size),
            "deviation_pct": dev, "spread_bound_pct": bound,
            "within_spread": bool(dev <= bound) if role == "candidate" else None,
            "best_success_pct": 100 * float(best["success_rate"]),
            "best_final_distance_mm": 1000 * float(best["final_distance"]),
            "last_physics_step": int(c["physics_step"].max()), "run_dir": str(r.path),
        })
    return pd.DataFrame(rows)


def compare(reference_paths, candidate_paths, grid_points: int = DEFAULT_POINTS) -> pd.DataFrame:
    return compare_groups(load(reference_paths), load(candidate_paths), grid_points)


def compare_groups(ref: dict, cand: dict, grid_points: int = DEFAULT_POINTS) -> pd.DataFrame:
    """compare() on runs already loaded ({action: [Run, ...]} per side, parl.report.load.load)."""
    frames = [compare_method(ref[a], cand[a], grid_points) for a in ref if a in cand]
    frames = [f for f in frames if len(f)]
    if not frames:
        raise ReportError("no method has runs on both sides and >= 2 reference seeds to measure the spread with")
    return pd.concat(frames, ignore_index=True)


def figure(ref: dict, cand: dict, names=("reference", "candidate"), grid_points: int = DEFAULT_POINTS):
    """One panel per method found on both sides (runs as parl.report.load.load gives them): every
    full-length reference seed's success curve (thin), their mean (dashed) and each candidate run
    (thick), on the grid the deviations use."""
    methods = sorted((a for a in ref if a in cand), key=method_sort_key)
    if not methods:
        raise ReportError("no method has runs on both sides")
    fig = Figure(figsize=(3.6 * len(methods), 3.2), layout="constrained")
    axes = fig.subplots(1, len(methods), squeeze=False)[0]
    for ax, a in zip(axes, methods):
        runs, roles, grid, curves, _, _ = full_length_curves(ref[a], cand[a], grid_points)
        c = color(a)
        refs = [y for role, y in zip(roles, curves) if role == "reference" and y is not None]
        for y in refs:
            ax.plot(grid, y, color=c, lw=0.8, alpha=0.45)
        if refs:
            ax.plot(grid, np.mean(refs, axis=0), color="k", ls="--", lw=1.2,
                    label=f"{names[0]} mean ({len(refs)} seeds; thin: each)")
        for r, role, y in zip(runs, roles, curves):
            if role == "candidate" and y is not None:
                ax.plot(grid, y, color="tab:red", lw=1.8, label=f"{names[1]} seed {r.seed}")
        ax.set_title(label(a))
        ax.set_ylim(-3, 103)
        ax.set_ylabel("evaluation success (%)")
        _steps_axis(ax)
        ax.legend(fontsize=7, loc="lower right")
    return fig


def markdown(table: pd.DataFrame, names=("reference", "candidate")) -> str:
    lines = [f"Success-curve deviation (mean absolute difference in percentage points over the shared "
             f"physics-step grid) of each {names[1]} run from the mean of the {names[0]} seeds, against "
             f"the {names[0]} seeds' own leave-one-out deviation.", "",
             "| method | run | seed | deviation (pp) | largest reference deviation (pp) | within the seed spread | "
             "best success (%) | final distance at best (mm) | grid (physics steps) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in table[~table["dropped"]].itertuples():
        verdict = "-" if r.role == "reference" else ("yes" if r.within_spread else "**no**")
        lines.append(f"| {r.label} | {names[0] if r.role == 'reference' else names[1]} | {r.seed} | "
                     f"{r.deviation_pct:.1f} | {r.spread_bound_pct:.1f} | {verdict} | {r.best_success_pct:.1f} | "
                     f"{r.best_final_distance_mm:.2f} | {r.grid_from:,.0f}-{r.grid_to:,.0f} ({int(r.n_points)}) |")
    out = table[table["dropped"]]
    if len(out):
        lines += ["", "Left out (last checkpoint short of 95 % of the method's longest run): " + "; ".join(
            f"{r.label} {names[0] if r.role == 'reference' else names[1]} seed {r.seed} at {r.last_physics_step:,}"
            for r in out.itertuples()) + "."]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m parl.report.seed_spread", description=__doc__.split("\n\n")[0])
    ap.add_argument("reference", type=Path, help="run or sweep dir of the reference learner (e.g. fp32)")
    ap.add_argument("candidate", type=Path, help="run or sweep dir of the changed learner (e.g. bf16)")
    ap.add_argument("--names", default="fp32,bf16", help="labels of the two sides (default fp32,bf16)")
    ap.add_argument("--points", type=int, default=DEFAULT_POINTS, help="grid points (default 41)")
    ap.add_argument("--out", type=Path, default=None, help="write the markdown here (and a .csv beside it)")
    ap.add_argument("--figure", type=Path, default=None,
                    help="also draw the curves (reference seeds, their mean, candidate runs) into this image")
    args = ap.parse_args(argv)
    names = tuple(args.names.split(","))
    if len(names) != 2 or not all(names):
        print(f"parl.report.seed_spread: --names={args.names!r}: allowed: two labels, comma-separated", file=sys.stderr)
        return 2
    if args.points < 2:
        print(f"parl.report.seed_spread: --points={args.points}: allowed: an integer >= 2", file=sys.stderr)
        return 2
    try:
        ref, cand = load([args.reference]), load([args.candidate])
        table = compare_groups(ref, cand, args.points)
    except ReportError as e:
        print(f"parl.report.seed_spread: {e}", file=sys.stderr)
        return 2
    text = markdown(table, names)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text)
        table.to_csv(args.out.with_suffix(".csv"), index=False)
    else:
        print(text, end="")
    if args.figure:
        save(figure(ref, cand, names, args.points), args.figure)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
