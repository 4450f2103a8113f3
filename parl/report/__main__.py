"""python -m parl.report <run or sweep dirs...> --out <dir>

Reads train.csv, eval.csv, config.yaml and trajectories/ of every run dir found below the given
paths and writes the figures (PNG) and results.md into --out, and the across-seed statistics
(parl.report.statistics: statistics.md, aggregate.csv, improvement.csv, first_100.csv,
motion_quality.csv, checkpoints.csv, curves_<x>.csv, success_curves.png; needs pandas and rliable,
skipped with a warning where they are not installed, or with --no-statistics). Exit status 2 with
a message naming the path when no run dir is found or an input file is malformed.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

from parl import code_trust  # noqa: E402
from parl.report import figures as F  # noqa: E402
from parl.report import tables as T  # noqa: E402
from parl.report.load import ReportError, budget_warnings, label, load  # noqa: E402


def write_statistics(groups, out, reps: int, seed: int, points: int = 50) -> str | None:
    """parl.report.statistics' tables into ``out``; returns None, or why it was skipped."""
    try:
        from parl.report import statistics as S
    except ImportError as e:   # pandas / rliable are project dependencies; an old venv may lack them
        return f"statistics.md not written: {e} (pip install -e . installs pandas and rliable)"
    S.write(S.compute(groups, reps=reps, seed=seed, n_points=points), out)
    return None


def build_report(paths, out, seed: int | None = None, window: int = 10, duplicates: str = "error",
                 statistics: bool = True, bootstrap_reps: int = 2000, bootstrap_seed: int = 0,
                 curve_points: int = 50, variants: dict | None = None) -> Path:
    """Write every figure and results.md (and, with ``statistics``, statistics.md and its CSVs)
    into ``out``; returns the path of results.md. ``variants`` {dir: name}: see load()."""
    groups = load(paths, duplicates=duplicates, variants=variants)
    paths = list(paths) + [f"{d} (as +{n})" for d, n in (variants or {}).items()]
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    pngs: list[tuple[str, str]] = []

    def put(fig, name, title):
        F.save(fig, out / name)
        pngs.append((title, name))

    put(F.fig_learning_curves(groups, window), "learning_curves.png",
        "Learning efficiency: training return and cumulative successful episodes")
    put(F.fig_endpoint_scatter(groups), "endpoint_xy.png", "Learning efficiency: training endpoint XY error")
    put(F.fig_task_performance(groups), "task_performance.png",
        "Task performance: evaluation success rate and final distance")
    put(F.fig_motion_quality(groups), "motion_quality.png", "Motion quality at the best checkpoint")
    notes = []
    for a, runs in groups.items():
        if len({r.budget_label for r in runs if r.budget is not None}) > 1:
            notes.append(f"{label(a)}: curves cover only the range all seeds reach.")
        n_ep = sorted({int((r.eval["physics_step"] == s).sum()) for r in runs for s in r.eval_steps()})
        if len(n_ep) > 1:
            notes.append(f"{label(a)}: checkpoints have different numbers of evaluation episodes "
                         f"({', '.join(map(str, n_ep))}).")
        if seed is not None and seed not in [r.seed for r in runs]:
            notes.append(f"{label(a)}: no seed {seed}; trajectories of the lowest evaluated seed instead.")
        run = F.best_trajectory_run(runs, seed if seed in [r.seed for r in runs] else None)
        if not run.eval["physics_step"].size:
            notes.append(f"{label(a)}: no evaluation yet, no trajectory figure.")
            continue
        try:
            fig = F.fig_trajectories(run)
        except ReportError as e:
            print(f"parl.report: warning: {e}", file=sys.stderr)
            notes.append(f"{label(a)}: trajectory figure skipped ({e}).")
            continue
        put(fig, f"trajectories_{a}.png",
            f"{label(a)}: evaluation trajectories at the best checkpoint (seed {run.seed})")

    if statistics:
        skipped = write_statistics(groups, out, bootstrap_reps, bootstrap_seed, curve_points)
        if skipped:
            print(f"parl.report: warning: {skipped}", file=sys.stderr)
            notes.append(skipped)

    runs_all = [r for rs in groups.values() for r in rs]
    warn = budget_warnings(groups)
    for w in warn:
        print(f"parl.report: warning: {w}", file=sys.stderr)
    md = ["# Results", "",
          f"{len(runs_all)} run(s) from: " + ", ".join(f"`{p}`" for p in paths) + ".", "",
          *[f"**Warning: {w}.**" for w in warn], *([""] if warn else []),
          "Best checkpoint per seed: highest evaluation success rate, ties to the lower mean final "
          "distance, then the earlier step. Metrics are means over all evaluation episodes of that "
          "checkpoint (completion time: successful episodes only). Table values are mean ± sample "
          "std (ddof=1) across seeds. *First 100 % success*: the first physics step at which a seed's "
          "evaluation success rate reached 100 %, averaged over the seeds that reached it.", "",
          "## Summary (best checkpoint)", "", T.results_table(groups),
          "## Motion quality vs best baseline", "", T.motion_vs_baseline_table(groups),
          "## Runs", "", T.runs_table(groups)]
    split = T.time_split_table(groups)
    if split:
        md += ["## Where the wall clock went", "", "Shares of each finished run's wall clock (summary.json "
               "\"time_s\", summed over the sessions of a resumed run). The ratios are the run's gradient "
               "steps per second over the update block's own rate: what the loop around the update costs.", "",
               split]
    md += ["## Figures", ""]
    for title, name in pngs:
        md += [f"### {title}", "", f"![{title}]({name})", ""]
    if (out / "statistics.md").is_file() and statistics:
        md += ["## Statistics", "", "IQM and mean with bootstrap CIs, probability of improvement, success-rate "
               "curves, first 100 %, motion quality at best and last checkpoints: [statistics.md](statistics.md).", ""]
    if notes:
        md += ["## Notes", ""] + [f"- {n}" for n in notes] + [""]
    md += [f"Training return curves: trailing moving average over {window} episodes, interpolated per seed "
           "onto a common physics-step grid over the range all seeds of a method cover.", ""]
    path = out / "results.md"
    path.write_text("\n".join(md))
    return path


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    p = argparse.ArgumentParser(prog="python -m parl.report", description=__doc__.splitlines()[0])
    p.add_argument("paths", nargs="*", help="run dirs, sweep dirs or outputs/ (searched recursively)")
    p.add_argument("--variant", action="append", default=[], metavar="DIR:NAME",
                   help="runs below DIR are reported as method <action>+NAME, next to the same actions "
                        "from the other paths (e.g. an ablation sweep); repeatable")
    p.add_argument("--out", required=True, help="directory for the PNGs and results.md")
    p.add_argument("--seed", type=int, default=None, help="seed whose trajectories are drawn (default: lowest)")
    p.add_argument("--smooth", type=int, default=10, help="moving-average window of the return curve, episodes")
    p.add_argument("--duplicates", choices=("error", "longest"), default="error",
                   help="two runs of one action and seed: fail, or keep the one with more physics steps")
    p.add_argument("--no-statistics", action="store_true", help="skip statistics.md and its CSVs")
    p.add_argument("--bootstrap-reps", type=int, default=2000,
                   help="bootstrap replications of every confidence interval (default 2000)")
    p.add_argument("--bootstrap-seed", type=int, default=0,
                   help="seed of the RandomState every bootstrap estimate starts from (default 0)")
    p.add_argument("--curve-points", type=int, default=50,
                   help="grid points of each success-rate curve of statistics.md (default 50)")
    code_trust.add_argument(p)   # a run's eval.metrics may name a metric outside parl
    a = p.parse_args(argv)
    code_trust.apply_arguments(a)
    if a.bootstrap_reps < 1 or a.curve_points < 1:
        p.error("--bootstrap-reps and --curve-points must be at least 1")
    variants = {}
    for v in a.variant:
        d, sep, name = v.rpartition(":")
        if not sep or not d or not name:
            p.error(f"--variant {v!r}: expected DIR:NAME")
        variants[d] = name
    if not a.paths and not variants:
        p.error("give at least one run or sweep dir (or --variant DIR:NAME)")
    try:
        path = build_report(a.paths, a.out, seed=a.seed, window=max(1, a.smooth), duplicates=a.duplicates,
                            statistics=not a.no_statistics, bootstrap_reps=a.bootstrap_reps,
                            bootstrap_seed=a.bootstrap_seed, curve_points=a.curve_points, variants=variants)
    except ReportError as e:
        print(f"parl.report: error: {e}", file=sys.stderr)
        return 2
    print(f"parl.report: wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
