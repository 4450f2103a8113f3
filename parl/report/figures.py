"""Figures of the paper's "Experiment Results" section, from loaded runs.

Every figure function takes ``groups`` ({action: [Run, ...]}, from :func:`parl.report.load.load`)
and returns a :class:`matplotlib.figure.Figure` built without pyplot, so it works under the Agg
backend of the CLI as inline in a notebook; :func:`save` writes it. What the figures plot (curves,
best checkpoints, across-seed mean and std) is computed by :mod:`parl.report.summary`.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle
from matplotlib.ticker import MaxNLocator, ScalarFormatter

from parl.report.load import METHOD_ORDER, ReportError, Run, budget_warnings, label
from parl.report.summary import (MOTION_METRICS, best_checkpoint, cumulative_success_curves, eval_curves, mean_std,
                                 return_curves)

_COLORS = {"apf": "tab:blue", "tcp_vel": "tab:orange", "tcp_pose": "tab:green", "vices": "tab:purple"}
_EXTRA = ["tab:brown", "tab:pink", "tab:olive", "tab:cyan", "tab:gray", "tab:red"]


def color(action: str, groups=None) -> str:
    if action in _COLORS:
        return _COLORS[action]
    unknown = sorted(a for a in (groups or [action]) if a not in METHOD_ORDER)
    i = unknown.index(action) if action in unknown else 0
    return _EXTRA[i % len(_EXTRA)]


def _steps_axis(ax) -> None:
    f = ScalarFormatter(useMathText=True)
    f.set_powerlimits((-3, 4))
    ax.xaxis.set_major_formatter(f)
    ax.set_xlabel("physics steps (1 kHz)")
    ax.grid(alpha=0.3)


def _band(ax, curve, action, groups, scale=1.0, marker=None, bounds=(-np.inf, np.inf)):
    """Mean line and a mean +- 1 std band, the band clipped to the quantity's `bounds` (a success
    rate lies in [0, 1], a distance is >= 0: a std band past them shows values no seed can have)."""
    grid, m, s, ys = curve
    c = color(action, groups)
    n = ys.shape[0]
    ax.plot(grid, m * scale, color=c, marker=marker, ms=3, label=f"{label(action)} ({n} seed{'' if n == 1 else 's'})")
    lo, hi = np.clip(m - s, *bounds), np.clip(m + s, *bounds)
    ax.fill_between(grid, lo * scale, hi * scale, color=c, alpha=0.2, lw=0)


def _budget_note(fig: Figure, groups) -> Figure:
    """The figure says itself when it pools budgets or compares methods at different ones
    (parl.report.load.budget_warnings), in red under its plots."""
    warn = budget_warnings(groups)
    if warn:
        fig.text(0.005, 0.002, "Warning: " + " | ".join(warn), fontsize=7, color="red", ha="left", va="bottom",
                 wrap=True)
    return fig


def _no_data(ax, what="no data") -> None:
    ax.text(0.5, 0.5, what, ha="center", va="center", transform=ax.transAxes, color="0.4")


def fig_learning_curves(groups: dict[str, list[Run]], window: int = 10) -> Figure:
    """Training episode return (smoothed) and cumulative successful episodes vs physics steps."""
    fig = Figure(figsize=(11, 4.2), layout="constrained")
    ax1, ax2 = fig.subplots(1, 2)
    any1 = any2 = False
    for a, runs in groups.items():
        rc = return_curves(runs, window)
        if rc is not None:
            _band(ax1, rc, a, groups)
            any1 = True
        cc = cumulative_success_curves(runs)
        if cc is not None:
            _band(ax2, cc, a, groups, bounds=(0.0, np.inf))
            any2 = True
    ax1.set_ylabel(f"episode return (moving avg., {window} ep.)" if window > 1 else "episode return")
    ax1.set_title("Training episode return")
    ax2.set_ylabel("successful training episodes")
    ax2.set_title("Cumulative successful episodes")
    ax2.yaxis.set_major_locator(MaxNLocator(integer=True))
    top = max(1.0, ax2.get_ylim()[1])
    ax2.set_ylim(-0.03 * top, top)  # an all-zero curve stays visible above the axis
    for ax, ok in ((ax1, any1), (ax2, any2)):
        _steps_axis(ax)
        if ok:
            ax.legend(fontsize=8)
        else:
            _no_data(ax, "no training episodes")
    fig.suptitle("Learning efficiency (mean $\\pm$ 1 std across seeds)")
    return _budget_note(fig, groups)


def fig_endpoint_scatter(groups: dict[str, list[Run]]) -> Figure:
    """Final peg-tip XY error relative to the true goal of every training episode, per method,
    coloured by training progress; the dashed circle is the success lateral tolerance."""
    n = len(groups)
    fig = Figure(figsize=(3.6 * n + 0.9, 3.9), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, n, sharex=True, sharey=True, squeeze=False)[0])
    sc = None
    vmax = max((r.last_step for rs in groups.values() for r in rs), default=1) or 1
    lim = 5.0
    for ax, (a, runs) in zip(axes, groups.items()):
        ex = np.concatenate([r.train["endpoint_err_x"] for r in runs]) * 1000.0
        ey = np.concatenate([r.train["endpoint_err_y"] for r in runs]) * 1000.0
        st = np.concatenate([r.train["physics_step"] for r in runs])
        ok = np.isfinite(ex) & np.isfinite(ey)
        if ok.any():
            sc = ax.scatter(ex[ok], ey[ok], c=st[ok], cmap="viridis", vmin=0, vmax=vmax, s=9, alpha=0.7,
                            edgecolors="none")
            lim = max(lim, float(np.nanmax(np.abs(np.concatenate([ex[ok], ey[ok]])))) * 1.08)
        else:
            _no_data(ax, "no training episodes")
        tol = next((r.success_lateral_tol for r in runs if r.success_lateral_tol), None)
        if tol:
            ax.add_patch(_circle(tol * 1000.0))
        ax.axhline(0, color="0.6", lw=0.6)
        ax.axvline(0, color="0.6", lw=0.6)
        ax.set_title(f"{label(a)} ({ok.sum()} episodes, {len(runs)} seeds)", fontsize=10)
        ax.set_xlabel("endpoint error x (mm)")
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("endpoint error y (mm)")
    axes[0].set_xlim(-lim, lim)
    axes[0].set_ylim(-lim, lim)
    if sc is not None:
        cb = fig.colorbar(sc, ax=list(axes), shrink=0.85)
        cb.set_label("physics step of episode end")
        cb.formatter = ScalarFormatter(useMathText=True)
        cb.formatter.set_powerlimits((-3, 4))
        cb.update_ticks()
    fig.suptitle("Training endpoint distribution\n(final peg-tip XY error to the true goal)")   # fits one panel
    return _budget_note(fig, groups)


def _circle(r_mm: float):
    return Circle((0, 0), r_mm, fill=False, ls="--", color="k", lw=0.9)


def fig_task_performance(groups: dict[str, list[Run]]) -> Figure:
    """Eval success rate (%) and mean final distance (mm) vs physics steps."""
    fig = Figure(figsize=(11, 4.2), layout="constrained")
    ax1, ax2 = fig.subplots(1, 2)
    n_ep = set()
    anyc = False
    for a, runs in groups.items():
        ec = eval_curves(runs)
        if ec is None:
            continue
        anyc = True
        n_ep.update(int((r.eval["physics_step"] == s).sum()) for r in runs for s in r.eval_steps())
        _band(ax1, ec["success_rate"], a, groups, 100.0, marker="o", bounds=(0.0, 1.0))
        _band(ax2, ec["final_distance"], a, groups, 1000.0, marker="o", bounds=(0.0, np.inf))
    ax1.set_ylabel("eval success rate (%)")
    ax1.set_ylim(-3, 103)
    ax1.set_title("Evaluation success rate")
    ax2.set_ylabel("mean final distance (mm)")
    ax2.set_title("Mean final peg-tip-to-goal distance")
    ax2.set_ylim(bottom=0)
    for ax in (ax1, ax2):
        _steps_axis(ax)
        if anyc:
            ax.legend(fontsize=8)
        else:
            _no_data(ax, "no evaluations")
    eps = "/".join(str(x) for x in sorted(n_ep)) or "0"
    fig.suptitle(f"Fixed-grid evaluation task performance ({eps} episodes per checkpoint; "
                 "mean $\\pm$ 1 std across seeds, clipped to the possible range)")
    return _budget_note(fig, groups)


def fig_motion_quality(groups: dict[str, list[Run]]) -> Figure:
    """Bars: across-seed mean of each seed's best-checkpoint metric (mean over all its episodes);
    error bars: std; markers: individual seeds."""
    fig = Figure(figsize=(12, 3.8), layout="constrained")
    axes = fig.subplots(1, len(MOTION_METRICS))
    bests = {a: [b for b in (best_checkpoint(r) for r in runs) if b is not None] for a, runs in groups.items()}
    actions = [a for a in groups if bests[a]]
    x = np.arange(len(actions))
    rng = np.random.default_rng(0)
    for ax, (k, title, unit) in zip(axes, MOTION_METRICS):
        for i, a in enumerate(actions):
            vals = np.array([b[k] for b in bests[a]])
            m, s = mean_std(vals)
            c = color(a, groups)
            ax.bar(i, m, yerr=s, color=c, alpha=0.55, capsize=4, edgecolor=c, width=0.65)
            jit = rng.uniform(-0.13, 0.13, vals.size) if vals.size > 1 else np.zeros(1)
            ax.scatter(i + jit, vals, color="k", s=14, zorder=3, marker="o")
        ax.set_xticks(x, [label(a) for a in actions], rotation=20 if len(actions) > 3 else 0)
        ax.set_title(title, fontsize=10)
        ax.set_ylabel(unit)
        ax.grid(axis="y", alpha=0.3)
        ax.ticklabel_format(axis="y", style="plain", useOffset=False)
        ax.set_ylim(bottom=0)
        if not actions:
            _no_data(ax, "no evaluations")
    fig.suptitle("Motion quality at each seed's best checkpoint (bars: across-seed mean, error bars: 1 std, "
                 "dots: seeds; each value is the mean over all episodes of the checkpoint)", fontsize=10)
    return _budget_note(fig, groups)


def best_trajectory_run(runs: list[Run], seed: int | None = None) -> Run:
    """The run whose trajectories are drawn: the given seed, else the lowest seed that has an
    evaluation."""
    if seed is not None:
        for r in runs:
            if r.seed == seed:
                return r
        raise ReportError(f"{label(runs[0].action)}: no run with seed {seed} (have {[r.seed for r in runs]})")
    for r in runs:
        if r.eval["physics_step"].size:
            return r
    return runs[0]


def fig_trajectories(run: Run, step: int | None = None) -> Figure:
    """Top (XY) and side (XZ) views of the peg-tip trajectories of the evaluation episodes of one
    checkpoint (default: the run's best), relative to the true goal, coloured by grid position."""
    if step is None:
        b = best_checkpoint(run)
        if b is None:
            raise ReportError(f"{run.path}: no evaluation, no trajectories to draw")
        step = b["step"]
    d = run.trajectory(step)
    pos, ep, goal, grid = d["pos"].astype(float), d["episode"].astype(int), d["goal"].astype(float), d["grid_mm"]
    succ = d["success"].astype(bool) if "success" in d else np.zeros(len(goal), bool)
    rel = (pos - goal[ep]) * 1000.0
    cells = sorted({(float(gx), float(gy)) for gx, gy in grid})
    cmap = _grid_colors(len(cells))
    fig = Figure(figsize=(11, 4.8), layout="constrained")
    top, side = fig.subplots(1, 2)
    for e in range(len(goal)):
        m = ep == e
        if not m.any():
            continue
        c = cmap[cells.index((float(grid[e][0]), float(grid[e][1])))]
        for ax, j in ((top, 1), (side, 2)):
            ax.plot(rel[m, 0], rel[m, j], color=c, lw=1.0, alpha=0.85)
            ax.plot(rel[m, 0][0], rel[m, j][0], "o", color=c, ms=4)
            ax.plot(rel[m, 0][-1], rel[m, j][-1], "*" if succ[e] else "x", color=c, ms=7 if succ[e] else 5)
    tol = run.success_lateral_tol
    if tol:
        top.add_patch(_circle(tol * 1000.0))
    for ax in (top, side):
        ax.plot(0, 0, "+", color="k", ms=12, mew=1.5)
        ax.grid(alpha=0.3)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x - x$_{goal}$ (mm)")
    top.set_ylabel("y - y$_{goal}$ (mm)")
    side.set_ylabel("z - z$_{goal}$ (mm)")
    top.set_title("Top view (XY)")
    side.set_title("Side view (XZ)")
    handles = [Line2D([], [], color=cmap[i], lw=2, label=f"({gx:+.0f}, {gy:+.0f}) mm")
               for i, (gx, gy) in enumerate(cells)]
    handles += [Line2D([], [], marker="o", color="0.3", ls="", label="start"),
                Line2D([], [], marker="*", color="0.3", ls="", ms=8, label="end, success"),
                Line2D([], [], marker="x", color="0.3", ls="", label="end, failure"),
                Line2D([], [], marker="+", color="k", ls="", ms=10, label="true goal")]
    fig.legend(handles=handles, loc="outside right center", fontsize=8, title="hole offset (grid)", title_fontsize=8)
    fig.suptitle(f"{run.label} seed {run.seed}: evaluation trajectories at checkpoint {step:,} "
                 f"({int(succ.sum())}/{len(goal)} successful)")
    return fig


def _grid_colors(n: int):
    cm = colormaps["tab10"] if n <= 10 else colormaps["turbo"]
    return [cm(i) if n <= 10 else cm(i / max(1, n - 1)) for i in range(n)]


def save(fig: Figure, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)
    return path
