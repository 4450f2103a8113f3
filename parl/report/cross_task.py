"""The cross-task page: which of the peg's conclusions hold on the other tasks, which reverse, which
stay open (issue #46).

    python -m parl.report.cross_task docs/results/confirmatory/runs \\
        docs/results/tasks/surface_following/runs peg_in_hole_tight=docs/results/tasks/peg_in_hole_tight/runs \\
        --out docs/results/tasks --cpu "AMD EPYC, 2 cores"

Each path holds the finished runs of one task, named by its runs' task (NAME=PATH names it: the
tight peg's runs are peg_in_hole's with other parameters, conf/task/peg_in_hole_tight.yaml) (its held-out evaluations, as the held-out page
reads them: parl.report.heldout); the first task given is the reference the others are read
against (the paper's peg). Per task: held-out success per method (selected checkpoints, two-level
bootstrap 95 % intervals over seeds and their episodes) and the motion figures; then the
questions, each a difference A - B of one figure computed on every task with the held-out page's
statistics (interval, permutation p over seeds, label established / suggestive / open). A
conclusion of the reference task (its label established or suggestive) *holds* on a task whose
difference is established with the same sign, *reverses* where it is established with the
opposite sign, and stays *open* otherwise; a question without a conclusion on the reference task
has none to carry. Per task also its learning curves and what they say of the budget
(parl.report.learning_budget). Writes README.md, cross_task.png, questions.csv (every figure
unrounded), learning_curves.png and learning_curves.csv.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from parl.report import heldout as H
from parl.report import learning_budget as LB
from parl.report.load import ReportError, label
from parl.report.statistics import Bootstrap, Evidence, evidence, interval

TERMINAL = "apf+terminal success"
BOUNDED_VICES = "vices+bounded reference"
# (question, A, B, figure, format of the difference); the question says where lower is better
QUESTIONS = (
    ("PA-RL against VICES: held-out success", H.PA_RL, "vices", "success", "{:+.1%}"),
    ("PA-RL against VICES: torque variation D_tau (lower is smoother)", H.PA_RL, "vices", "torque_variation",
     "{:+.4f}"),
    ("PA-RL against VICES: A_RMS (lower is smoother)", H.PA_RL, "vices", "rms_acceleration", "{:+.3f}"),
    ("PA-RL against VICES: peak force (lower is gentler)", H.PA_RL, "vices", "peak_force", "{:+.2f}"),
    ("PA-RL against VICES: completion time (lower is faster)", H.PA_RL, "vices", "completion_time", "{:+.2f}"),
    ("The success reading: PA-RL terminal against absorbing", TERMINAL, H.PA_RL, "success", "{:+.1%}"),
    ("The reversal against the paper: PA-RL against VICES, both with terminal success", TERMINAL,
     "vices+terminal success", "success", "{:+.1%}"),
    ("The field under the same bounded reference: PA-RL against bounded VICES, success", H.PA_RL, BOUNDED_VICES,
     "success", "{:+.1%}"),
    ("The field under the same bounded reference: D_tau", H.PA_RL, BOUNDED_VICES, "torque_variation", "{:+.4f}"),
    ("The field under the same bounded reference: A_RMS", H.PA_RL, BOUNDED_VICES, "rms_acceleration", "{:+.3f}"),
    ("PA-RL against TCP-Pose: held-out success", H.PA_RL, "tcp_pose", "success", "{:+.1%}"),
)
FIGURES = (("success", "success", "{:.1%}"), ("peak_force", "peak force (N)", "{:.2f}"),
           ("torque_variation", "D_tau (N m)", "{:.4f}"), ("rms_acceleration", "A_RMS (m/s²)", "{:.3f}"),
           ("completion_time", "completion time (s)", "{:.2f}"))


def split_name(arg: str) -> tuple[str | None, str]:
    """(name or None, path) of a NAME=PATH or PATH argument."""
    name, sep, path = arg.partition("=")
    return (name, path) if sep and name and "/" not in name else (None, arg)


def load_task(arg: str) -> tuple[str, pd.DataFrame, pd.DataFrame]:
    """(task name, run rows, episodes) of the held-out runs under a NAME=PATH or PATH argument."""
    name, path = split_name(arg)
    df = H.load_rows([path])
    df = df[df["heldout"]]
    if df.empty:
        raise ReportError(f"{path}: no run with a held-out evaluation (python -m parl.replay.heldout RUN)")
    return name or str(df["task"].iloc[0]), df, H.load_episodes([path], set(df["condition"]))


def task_evidence(ep: pd.DataFrame, a: str, b: str, fig: str, bs: Bootstrap) -> Evidence | None:
    return evidence(H.seeds(ep, a, "selected", fig), H.seeds(ep, b, "selected", fig), bs)


def verdict(reference: Evidence | None, other: Evidence | None) -> str:
    """What the reference task's conclusion becomes on another task (module docstring)."""
    if reference is None:
        return "not run on the reference task"
    if reference.label == "open":
        return "no conclusion on the reference task"
    if other is None:
        return "not run"
    if other.label == "established":
        return "holds" if np.sign(other.difference) == np.sign(reference.difference) else "**reverses**"
    lean = "same" if np.sign(other.difference) == np.sign(reference.difference) else "opposite"
    return f"open ({other.label}, {lean} direction)"


def method_table(df: pd.DataFrame, ep: pd.DataFrame, bs: Bootstrap) -> str:
    rows = []
    for c in H.ordered(df["condition"]):
        cells = [label(c), str(int((df["condition"] == c).sum()))]
        for fig, _, f in FIGURES:
            cells.append(H.fmt_ci(interval(H.seeds(ep, c, "selected", fig), bs), f))
        rows.append(cells)
    return H.md_table(["method", "seeds"] + [lab for _, lab, _ in FIGURES], rows)


def run_facts(df: pd.DataFrame, arg: str) -> str:
    """Budget, episodes, commits of a task's runs (what a reader needs besides the figures)."""
    path = split_name(arg)[1]
    steps = sorted({int(json.loads((Path(d) / "summary.json").read_text())["physics_steps"] // 100000) / 10
                    for d in H.finished_dirs([path]) if (Path(d) / "heldout.json").is_file()})
    prov = Path(path).parent / "provenance.csv"
    commits = ""
    if prov.is_file():
        p = pd.read_csv(prov)
        p = p[p["run"].isin(set(df["run"]))]
        commits = "; commits " + ", ".join(sorted({c[:7] for c in p["commit"]})) if len(p) else ""
    return (f"{len(df)} held-out run{'s' * (len(df) != 1)}, {'/'.join(f'{s:g}' for s in steps)} x10^6 physics steps each, "
            f"{int(df['heldout_episodes'].min())} held-out episodes per run{commits}")


def questions(tasks: list[tuple[str, pd.DataFrame, pd.DataFrame]], bs: Bootstrap) -> tuple[list, list]:
    """(table rows, questions.csv records): each question on every task, with its verdict."""
    rows, records = [], []
    ref_task = tasks[0][0]
    for q, a, b, fig, f in QUESTIONS:
        ref = task_evidence(tasks[0][2], a, b, fig, bs)
        for k, (task, _, ep) in enumerate(tasks):
            e = ref if k == 0 else task_evidence(ep, a, b, fig, bs)
            v = "(the reference)" if k == 0 else verdict(ref, e)
            rows.append([q if k == 0 else "", task, f"{label(a)} - {label(b)}"] + H.evidence_cells(e, f) + [v])
            records.append({**H.evidence_record("cross_task", q, f"{a} - {b}", fig, e), "task": task,
                            "reference_task": ref_task, "verdict": v})
    return rows, records


def figure(tasks: list[tuple[str, pd.DataFrame, pd.DataFrame]], bs: Bootstrap) -> Figure:
    conditions = H.ordered(set().union(*(set(df["condition"]) for _, df, _ in tasks)))
    fig = Figure(figsize=(max(6.0, 1.6 * len(conditions) * len(tasks) / 2 + 2), 4))
    ax = fig.subplots()
    width = 0.8 / max(len(tasks), 1)
    for k, (task, df, ep) in enumerate(tasks):
        x = np.arange(len(conditions)) + (k - (len(tasks) - 1) / 2) * width
        est = [interval(H.seeds(ep, c, "selected", "success"), bs) for c in conditions]
        m = np.array([e[0] for e in est])
        err = np.array([[e[0] - e[1], e[2] - e[0]] if not math.isnan(e[0]) else [0, 0] for e in est]).T
        ax.bar(x, np.nan_to_num(m), width, yerr=err, capsize=3, label=task, color=f"C{k}")
    ax.set_xticks(np.arange(len(conditions)), [label(c) for c in conditions], fontsize=8)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("held-out success (selected checkpoint)")
    ax.set_title("Held-out success per task and method: means over seeds, two-level 95 % intervals", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def page(tasks, facts: list[str], budgets: list[dict], rows: list, bs: Bootstrap, cpu: str | None) -> str:
    parts = ["# The interfaces across tasks", "",
             f"Built by `python -m parl.report.cross_task` from the committed runs of {len(tasks)} tasks; the "
             f"reference task is {tasks[0][0]}. Each figure is a mean over seeds of the held-out episodes of each "
             "run's selected checkpoint, with its two-level bootstrap 95 % interval; each question is a difference "
             "A - B with the held-out page's statistics (permutation p over seeds, the smallest p the seeds allow, "
             "the difference detectable at 80 % power) and its label: **established** (interval excludes 0 and "
             "p < 0.05), **suggestive** (one of the two), **open** (neither). A conclusion of the reference task "
             "(established or suggestive there) holds on a task where the difference is established in the same "
             "direction, reverses where it is established in the opposite one, and stays open otherwise.", "",
             "![held-out success per task](cross_task.png)", "",
             "![learning curves per task](learning_curves.png)", ""]
    for (task, df, ep), fact, cs in zip(tasks, facts, budgets):
        parts += [f"## {task}", "", fact + ".", "", method_table(df, ep, bs), "",
                  "Learning curves (training-time success of the finished runs; the plateau rule of "
                  f"parl.report.learning_budget: a {LB.WINDOW}-evaluation running mean, flat once it stays within "
                  f"{LB.BAND:.2f} of its final level for at least {LB.HOLD / 1e6:g}x10^6 physics steps, rising where "
                  f"the last {LB.SLOPE_SPAN / 1e6:g}x10^6 gain more than {LB.BAND:.2f} per 10^6). "
                  + LB.budget_sentence(cs), "", LB.table(cs), ""]
    parts += ["## The reference task's conclusions on each task", "",
              H.md_table(["question", "task", "A - B"] + H.EVIDENCE_HEAD + ["on this task"], rows), ""]
    return "\n".join(parts + H.cpu_lines(cpu))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m parl.report.cross_task", description=__doc__.split("\n\n")[0])
    p.add_argument("paths", nargs="+", help="one path per task with its held-out run dirs; the first is the reference")
    H.add_page_arguments(p, "README.md, cross_task.png, questions.csv, learning_curves.png, learning_curves.csv")
    args = p.parse_args(argv)
    try:
        tasks = [load_task(path) for path in args.paths]
    except (ReportError, FileNotFoundError, KeyError, ValueError) as e:
        print(f"parl.report.cross_task: {e}", file=sys.stderr)
        return 2
    names = [t for t, _, _ in tasks]
    if len(set(names)) != len(names):
        print(f"parl.report.cross_task: two paths have the same task name ({', '.join(names)}): give one path per "
              "task, NAME=PATH where two tasks share a name (a preset of another's parameters)", file=sys.stderr)
        return 2
    bs = Bootstrap(reps=args.reps)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows, records = questions(tasks, bs)
    pd.DataFrame(records).to_csv(out / "questions.csv", index=False)
    figure(tasks, bs).savefig(out / "cross_task.png", dpi=110)
    budgets = [LB.curves([split_name(path)[1]]) for path in args.paths]
    pd.DataFrame([r for (t, _, _), cs in zip(tasks, budgets) for r in LB.records(t, cs)]).to_csv(
        out / "learning_curves.csv", index=False)
    LB.figure([(t, cs) for (t, _, _), cs in zip(tasks, budgets)]).savefig(out / "learning_curves.png", dpi=110)
    facts = [run_facts(df, path) for (_, df, _), path in zip(tasks, args.paths)]
    (out / "README.md").write_text(page(tasks, facts, budgets, rows, bs, args.cpu))
    print(f"parl.report.cross_task: {len(tasks)} tasks -> {out / 'README.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
