"""`python -m parl.report.status SWEEP_OR_RUN_DIR`: where each run of a sweep stands, and
whether its CSVs are whole.

Per run: budget progress (in the run's budget unit; summary.json's count for a finished run, the
last finished training episode's for an unfinished one), decisions, gradient steps, wall clock,
for an unfinished run the wall clock it still needs at its pace over the last half hour,
evaluations so far, the last evaluation's success, the age of checkpoint.pt, finished or not.
Integrity of what a resumed run wrote (README, "Sweeps"):

* train.csv: episode numbers consecutive (no gap, no duplicate) and physics_step never
  decreasing;
* eval.csv: every checkpoint has exactly grid^2 x trials episodes, each (grid cell, trial) once,
  checkpoints strictly increasing, and as many as the protocol asks for at that progress
  (one at the start if eval.at_start, then one per eval.every of the budget unit).

The critic column is the bound check of parl.report.critic_bound: the critics' estimate q_policy against
the largest return the task can pay; a critic above it has diverged, which counts as a problem.

A warning (printed, not a problem: the exit status ignores it) marks a run whose evaluation
success collapsed (`success_collapse`; with the terminal reading of success only while its mean
evaluation return rose: the signature of a task that pays more for not succeeding, docs/design.md,
"Success value"; check the run with scripts/success_incentive.py).

Exit status 1 if any run's CSVs fail a check or its critic has diverged, so a sweep script can
stop on it.
"""
from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from omegaconf import OmegaConf

from parl.evaluation.schedule import EvalSchedule
from parl.report.critic_bound import bound_check
from parl.report.load import ReportError, find_run_dirs

UNIT_COLUMN = {"decisions": "decision_step", "physics_steps": "physics_step"}


@dataclass
class RunStatus:
    run_dir: Path
    unit: str
    amount: int
    progress: int = 0                # in the budget unit
    decisions: int = 0
    gradient_steps: int = 0
    wall_s: float = 0.0
    evaluations: int = 0
    last_success: float = float("nan")
    checkpoint_age_s: float | None = None
    finished: bool = False
    critic: str = "-"                # q_policy / its bound (parl.report.critic_bound), "-" before any update
    left_s: float | None = None      # wall clock still needed at the run's recent pace (unfinished runs)
    problems: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)


def _rows(path: Path) -> list[dict]:
    if not path.is_file():
        return []
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def check_train(rows: list[dict]) -> list[str]:
    """Gaps or duplicates in train.csv's episode numbers, and physics steps going back."""
    out = []
    eps = [int(r["episode"]) for r in rows]
    for a, b in zip(eps, eps[1:]):
        if b != a + 1:
            out.append(f"train.csv: episode {a} followed by {b} ({'duplicate' if b <= a else 'gap'})")
    steps = [int(r["physics_step"]) for r in rows]
    out += [f"train.csv: physics_step goes back from {a} to {b}" for a, b in zip(steps, steps[1:]) if b < a]
    return out


def check_eval(rows: list[dict], episodes_per_eval: int, expected_evals: tuple[int, int] | None) -> list[str]:
    """Each checkpoint whole (episodes_per_eval rows, each grid cell and trial once), checkpoints
    strictly increasing, and (if given) as many as the protocol expects."""
    out, order, cells = [], [], {}
    for r in rows:
        s = int(r["physics_step"])
        if not order or order[-1] != s:
            if s in cells:
                out.append(f"eval.csv: checkpoint {s} appears twice")
            order.append(s)
            cells.setdefault(s, [])
        cells[s].append((r["grid_x_mm"], r["grid_y_mm"], r["trial"]))
    for s, c in cells.items():
        if len(c) != episodes_per_eval or len(set(c)) != len(c):
            out.append(f"eval.csv: checkpoint {s} has {len(c)} episodes ({len(set(c))} distinct), "
                       f"expected {episodes_per_eval}")
    out += [f"eval.csv: checkpoint {b} after {a}" for a, b in zip(order, order[1:]) if b <= a]
    if expected_evals is not None and not expected_evals[0] <= len(cells) <= expected_evals[1]:
        lo, hi = expected_evals
        out.append(f"eval.csv: {len(cells)} checkpoints, the protocol expects {lo if lo == hi else f'{lo}-{hi}'} "
                   "at this progress")
    return out


PACE_WINDOW_S = 1800.0   # the recent pace: the train.csv rows of the last half hour of the run's wall clock


def time_left(train: list[dict], column: str, amount: int) -> float | None:
    """Seconds of wall clock the run still needs at its pace over its last PACE_WINDOW_S (its
    evaluations included: they recur within the window), None before two rows span any time.
    The pace of a run's warm-up (collection without updates) is faster than what follows, so an
    estimate made then is low."""
    if len(train) < 2:
        return None
    t_end, p_end = float(train[-1]["wall_time"]), int(train[-1][column])
    first = next((r for r in train if float(r["wall_time"]) >= t_end - PACE_WINDOW_S), train[0])
    dt, dp = t_end - float(first["wall_time"]), p_end - int(first[column])
    if dt <= 0 or dp <= 0:
        return None
    return max(0, amount - p_end) * dt / dp


def success_collapse(rows: list[dict], min_best: float = 0.25, success_value: str = "terminal") -> str | None:
    """A warning if the last evaluation's success is at most half the best one's (the best at least
    min_best); else None. With the terminal reading of success it warns only when the mean
    evaluation return rose meanwhile: the signature of a task that pays more for not succeeding.
    With the absorbing reading that signature means nothing (the logged return ends at success,
    the learner's does not), so any such collapse warns, pointing at jams and the incentive check."""
    by_step: dict[int, list[dict]] = {}
    for r in rows:
        by_step.setdefault(int(r["physics_step"]), []).append(r)
    if len(by_step) < 2:
        return None
    steps = sorted(by_step)
    succ = {k: sum(float(r["success"]) for r in by_step[k]) / len(by_step[k]) for k in steps}
    ret = {k: sum(float(r["return"]) for r in by_step[k]) / len(by_step[k]) for k in steps}
    best, last = max(steps, key=lambda k: (succ[k], -k)), steps[-1]
    if succ[best] < min_best or succ[last] > succ[best] / 2:
        return None
    fell = f"success {100 * succ[best]:.0f} % at physics step {best:,} -> {100 * succ[last]:.0f} % at the last evaluation"
    if success_value == "terminal":
        if ret[last] <= ret[best]:
            return None
        return (f"{fell} while the mean evaluation return rose {ret[best]:,.0f} -> {ret[last]:,.0f}: does the "
                f"task pay more for not succeeding? (docs/design.md, \"Success value\"; scripts/success_incentive.py)")
    return (f"{fell} (learner: {success_value} success): jammed short of the goal, or paid to stop there? "
            f"(the evaluation's final distances; scripts/success_incentive.py, scripts/critic_slice.py)")


def run_status(run_dir: Path) -> RunStatus:
    cfg = OmegaConf.load(run_dir / "config.yaml")
    unit, amount = str(cfg.budget.unit), int(cfg.budget.amount)
    st = RunStatus(run_dir, unit, amount)
    train = _rows(run_dir / "train.csv")
    ev = _rows(run_dir / "eval.csv")
    summary = run_dir / "summary.json"
    sj = json.loads(summary.read_text()) if summary.is_file() else {}
    st.finished = bool(sj.get("finished"))
    if st.finished:       # the run's own end count (train.csv's last row is its last whole episode)
        st.progress = int(sj["physics_steps"] if unit == "physics_steps" else sj["decisions"])
        st.decisions, st.gradient_steps, st.wall_s = int(sj["decisions"]), int(sj["updates"]), float(sj["wall_time_s"])
    elif train:           # an unfinished run: as of its last finished training episode
        last = train[-1]
        st.progress = int(last[UNIT_COLUMN[unit]])
        st.decisions, st.gradient_steps = int(last["decision_step"]), int(last["gradient_step"])
        st.wall_s = float(last["wall_time"])
        st.left_s = time_left(train, UNIT_COLUMN[unit], amount)
    ck = run_dir / "checkpoint.pt"
    st.checkpoint_age_s = time.time() - ck.stat().st_mtime if ck.is_file() else None
    schedule = EvalSchedule.of_config(cfg) if "grid_mm" in cfg.eval else None
    per_eval = schedule.episodes if schedule is not None else None
    steps = sorted({int(r["physics_step"]) for r in ev})
    st.evaluations = len(steps)
    if steps:
        last_rows = [r for r in ev if int(r["physics_step"]) == steps[-1]]
        st.last_success = sum(float(r["success"]) for r in last_rows) / len(last_rows)
        # progress at the last evaluation, in the budget unit (the train.csv row of an episode
        # ending after it is what the CSV has; evaluations are at batch boundaries)
        eval_progress = int(last_rows[-1][UNIT_COLUMN[unit]])
    else:
        eval_progress = 0
    st.problems += check_train(train)
    if per_eval:
        expected = schedule.held_by(eval_progress, st.finished) if ev else None
        st.problems += check_eval(ev, per_eval, expected)
    if ev and "return" in ev[0]:
        w = success_collapse(ev, success_value=str(cfg.algo.get("success_value", "terminal")))
        if w:
            st.warnings.append(w)
    b = bound_check(run_dir)
    if b is not None:
        st.critic = f"{b.q_last:,.0f} / {b.bound_last:,.0f}"
        if b.diverged:
            st.problems.append(f"critic: q_policy {b.q_last:,.0f} above the largest payable return {b.bound_last:,.0f} "
                               f"since physics step {b.first_above:,.0f} (diverged; python -m parl.replay.critic --returns)")
    return st


def _age(s: float | None) -> str:
    return "-" if s is None else f"{s / 60:.0f} min"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m parl.report.status", description=__doc__.split("\n\n")[0])
    ap.add_argument("path", type=Path, help="a sweep dir (its run dirs: the dirs below it with config.yaml and train.csv) or a run dir")
    args = ap.parse_args(argv)
    if not args.path.is_dir():
        print(f"parl.report.status: {args.path}: no such directory", file=sys.stderr)
        return 2
    try:
        dirs = find_run_dirs([args.path])   # the report's own discovery (config.yaml + train.csv)
    except ReportError as e:
        print(f"parl.report.status: {args.path}: no run dirs ({e})", file=sys.stderr)
        return 2
    print("| run | progress | decisions | gradient steps | wall clock | left at recent pace | evaluations | last success | "
          "checkpoint age | critic q / bound | state |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    bad = 0
    statuses = [run_status(d) for d in dirs]
    for d, s in zip(dirs, statuses):
        pct = 100.0 * s.progress / s.amount
        state = "finished" if s.finished else "unfinished"
        print(f"| {d.name} | {pct:.1f} % of {s.amount:,} {s.unit} | {s.decisions:,} | {s.gradient_steps:,} | "
              f"{s.wall_s / 3600:.2f} h | {'-' if s.left_s is None else f'{s.left_s / 3600:.2f} h'} | {s.evaluations} | {100 * s.last_success:.1f} % | "
              f"{_age(s.checkpoint_age_s)} | {s.critic} | {state} |")
        bad += bool(s.problems)
        for p in s.problems:
            print(f"  PROBLEM {d.name}: {p}")
        for w in s.warnings:
            print(f"  WARNING {d.name}: {w}")
    print(f"{len(dirs)} runs, {sum(s.finished for s in statuses)} finished, {bad} with problems")
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
