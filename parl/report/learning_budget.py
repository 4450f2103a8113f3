"""Where a task's learning curves flatten, and what that says of its budget (issue #46, item 1).

A condition's curve is its training-time success per evaluation (eval.csv: each evaluation's
episodes), averaged over its finished seeds, evaluation by evaluation (every run of a sweep
evaluates at the same interval; the x value is the seeds' median physics step of that
evaluation). The rule that reads a plateau off it, fixed before the VICES curves came in:

- smooth with a running mean over WINDOW evaluations (10^6 physics steps at the 250,000 interval);
- the final level is the smoothed value at the last evaluation (the mean of the last WINDOW);
- the curve is flat from the first evaluation after which every smoothed value stays within BAND of
  the final level (BAND = 0.10: about two binomial standard errors of one seed's 4 x 27 episodes at
  a success of 0.7, so one seed's noise alone rarely leaves it);
- the slope is the least-squares slope of the raw curve over its last SLOPE_SPAN physics steps.

Verdicts: "no success" (the smoothed curve never reaches NOTHING), "still rising" (slope above
BAND per 10^6 physics steps), "flat from X" (flat for at least HOLD physics steps before the last
evaluation), else "not flat by the cap". A budget is where every compared condition's curve is flat;
a condition still rising at the cap is read there before its plateau, so its figure at the cap is
a lower bound of what a longer run would reach.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from parl.report import heldout as H
from parl.report.load import label

WINDOW = 4
BAND = 0.10
HOLD = 1_000_000
SLOPE_SPAN = 2_000_000
NOTHING = 0.05
MILLION = 1_000_000


@dataclass(frozen=True)
class Curve:
    condition: str
    seeds: tuple[int, ...]
    steps: np.ndarray          # physics step of each evaluation (median over seeds)
    per_seed: np.ndarray       # [seed, evaluation] training-time success

    @property
    def success(self) -> np.ndarray:
        return self.per_seed.mean(axis=0)


@dataclass(frozen=True)
class Plateau:
    level: float               # the final level (smoothed value at the last evaluation)
    onset: float | None        # physics step from which the smoothed curve stays within BAND of it
    slope: float               # success per 10^6 physics steps over the last SLOPE_SPAN
    cap: float                 # the last evaluation's physics step
    verdict: str


def run_curve(run_dir: Path) -> tuple[np.ndarray, np.ndarray]:
    """(physics steps, success) of each training-time evaluation of one run, in order."""
    per_eval = H.per_evaluation_success(pd.read_csv(run_dir / "eval.csv"))
    return per_eval.index.to_numpy(dtype=float), per_eval.to_numpy(dtype=float)


def curves(paths) -> dict[str, Curve]:
    """condition -> its curve, from the finished runs under paths (in the page's condition order)."""
    found: dict[str, list[tuple[int, np.ndarray, np.ndarray]]] = {}
    for d in H.finished_dirs(paths):
        who = H.identity(d)
        found.setdefault(who["condition"], []).append((who["seed"], *run_curve(d)))
    out = {}
    for c in H.ordered(found):
        runs = sorted(found[c], key=lambda r: r[0])
        n = min(len(r[1]) for r in runs)       # a shorter run (another preset) cuts every seed's curve
        out[c] = Curve(c, tuple(r[0] for r in runs), np.median([r[1][:n] for r in runs], axis=0),
                       np.array([r[2][:n] for r in runs]))
    return out


def smoothed(success: np.ndarray, window: int = WINDOW) -> np.ndarray:
    """Trailing running mean (the first values average what there is so far)."""
    c = np.cumsum(np.insert(success, 0, 0.0))
    k = np.arange(1, len(success) + 1)
    lo = np.maximum(k - window, 0)
    return (c[k] - c[lo]) / (k - lo)


def plateau(curve: Curve) -> Plateau:
    """The rule of the module docstring on one curve."""
    steps, s = curve.steps, smoothed(curve.success)
    level, cap = float(s[-1]), float(steps[-1])
    outside = np.flatnonzero(np.abs(s - level) > BAND)
    first = outside[-1] + 1 if outside.size else 0
    onset = float(steps[first]) if first < len(steps) else None
    tail = steps >= cap - SLOPE_SPAN
    slope = float(np.polyfit(steps[tail] / MILLION, curve.success[tail], 1)[0]) if tail.sum() >= 2 else 0.0
    if s.max() < NOTHING:
        verdict = "no success"
    elif slope > BAND:
        verdict = "still rising"
    elif onset is not None and onset <= cap - HOLD:
        verdict = f"flat from {onset / MILLION:.2f}x10^6"
    else:
        verdict = "not flat by the cap"
    return Plateau(level, onset, slope, cap, verdict)


def at(curve: Curve, smooth: np.ndarray, step: float) -> float:
    """The smoothed curve `smooth` at the last evaluation at or before step (NaN before the first)."""
    k = np.flatnonzero(curve.steps <= step + 0.01 * MILLION)
    return float(smooth[k[-1]]) if k.size else float("nan")


def table(cs: dict[str, Curve]) -> str:
    marks = [1, 2, 3, 4, 5]
    rows = []
    for c, cv in cs.items():
        p, smooth = plateau(cv), smoothed(cv.success)
        rows.append([label(c), str(len(cv.seeds))] + [f"{at(cv, smooth, m * MILLION):.2f}" for m in marks]
                    + [f"{p.level:.2f}", f"{p.slope:+.2f}", p.verdict])
    return H.md_table(["condition", "seeds"] + [f"{m}x10^6" for m in marks]
                      + ["final level", "slope, last 2x10^6 (per 10^6)", "curve"], rows)


def budget_sentence(cs: dict[str, Curve], compared=("apf", "vices")) -> str:
    """What the curves say of the budget the runs used (their last evaluation)."""
    if not cs:
        return "No finished run: no curve."
    ps = {c: plateau(cv) for c, cv in cs.items()}
    cap = max(p.cap for p in ps.values())
    flat = {c: p for c, p in ps.items() if p.verdict.startswith("flat")}
    parts = [f"Budget {cap / MILLION:.0f}x10^6 physics steps per run (the last evaluation of the curves)."]
    if flat:
        latest = max(p.onset for p in flat.values())
        parts.append(f"Flat by the rule: {', '.join(label(c) for c in flat)} (the latest from "
                     f"{latest / MILLION:.2f}x10^6), so for {'it' if len(flat) == 1 else 'them'} the budget is past the "
                     "plateau.")
    other = {c: p for c, p in ps.items() if c not in flat}
    if other:
        one = len(other) == 1
        parts.append("Not flat: " + ", ".join(f"{label(c)} ({p.verdict})" for c, p in other.items())
                     + f"; at this budget {'its figure is' if one else 'their figures are'} read before a plateau, "
                       "a lower bound of what a longer run would reach.")
    missing = [label(c) for c in compared if c not in cs]
    if missing:
        parts.append(f"No finished curve yet for {', '.join(missing)}: the budget is not yet confirmed for the "
                     "comparison.")
    return " ".join(parts)


def records(task: str, cs: dict[str, Curve]) -> list[dict]:
    """learning_curves.csv's rows of one task: each condition's curve and its plateau reading."""
    out = []
    for c, cv in cs.items():
        p = plateau(cv)
        for k, (step, v, sm) in enumerate(zip(cv.steps, cv.success, smoothed(cv.success))):
            out.append({"task": task, "condition": c, "seeds": len(cv.seeds), "evaluation": k,
                        "physics_step": step, "success": v, "smoothed": sm, "final_level": p.level,
                        "onset": p.onset, "slope_per_million": p.slope, "verdict": p.verdict})
    return out


def figure(tasks: list[tuple[str, dict[str, Curve]]]) -> Figure:
    """One panel per task: each condition's mean curve over its seeds and its seeds' range."""
    fig = Figure(figsize=(4.6 * len(tasks) + 0.4, 3.8), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(tasks), sharey=True, squeeze=False)[0])
    # one colour per condition on every panel
    colours = {c: f"C{k % 10}" for k, c in enumerate(H.ordered(set().union(*(cs for _, cs in tasks))))}
    for ax, (task, cs) in zip(axes, tasks):
        for c, cv in cs.items():
            x = cv.steps / MILLION
            colour = colours[c]
            ax.plot(x, smoothed(cv.success), color=colour, lw=1.6, label=f"{label(c)} ({len(cv.seeds)})")
            if len(cv.seeds) > 1:
                ax.fill_between(x, cv.per_seed.min(axis=0), cv.per_seed.max(axis=0), color=colour, alpha=0.12, lw=0)
            p = plateau(cv)
            if p.onset is not None and p.verdict.startswith("flat"):
                ax.axvline(p.onset / MILLION, color=colour, ls=":", lw=1)
        ax.set_title(task, fontsize=9)
        ax.set_xlabel("physics steps (x10^6)")
        ax.set_ylim(-0.02, 1.02)
        ax.legend(fontsize=6.5, loc="upper left")
    axes[0].set_ylabel(f"training-time success ({WINDOW}-evaluation mean)")
    fig.suptitle("Learning curves: mean over seeds (line), seeds' range (band), plateau onset (dotted)", fontsize=9)
    return fig
