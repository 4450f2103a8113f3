"""Summaries and figures of the paper's "Experiment Results" section, from loaded runs.

Every figure function takes ``groups`` ({action: [Run, ...]}, from :func:`parl.report.load.load`)
and returns a :class:`matplotlib.figure.Figure` built without pyplot, so it works under the Agg
backend of the CLI as inline in a notebook; :func:`save` writes it.

Across-seed statistics: mean and sample standard deviation (ddof=1; 0 for a single seed).
Curves are interpolated per seed onto a common physics-step grid spanning the range every seed
of the method covers (linear for returns and eval metrics, step-wise for cumulative counts).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import MaxNLocator, ScalarFormatter

from parl.evaluation.metrics import aggregate
from parl.evaluation.selection import select_best_checkpoint
from parl.report.load import METHOD_ORDER, ReportError, Run, label

_COLORS = {"apf": "tab:blue", "tcp_vel": "tab:orange", "tcp_pose": "tab:green", "vices": "tab:purple"}
_EXTRA = ["tab:brown", "tab:pink", "tab:olive", "tab:cyan", "tab:gray", "tab:red"]

# Motion-quality metrics: eval.csv column, axis title, unit.
MOTION_METRICS = (("peak_force", "Peak force", "N"),
                  ("torque_variation", "Torque variation $D_\\tau$", "N m"),
                  ("path_length", "Path length", "m"),
                  ("rms_acceleration", "RMS acceleration", "m/s$^2$"))


def color(action: str, groups=None) -> str:
    if action in _COLORS:
        return _COLORS[action]
    unknown = sorted(a for a in (groups or [action]) if a not in METHOD_ORDER)
    i = unknown.index(action) if action in unknown else 0
    return _EXTRA[i % len(_EXTRA)]


# ----------------------------------------------------------------------------------------------
# statistics


def mean_std(values) -> tuple[float, float]:
    """Mean and sample std (ddof=1; 0 for one value) of the finite values; (nan, nan) if none."""
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], dtype=float)
    if v.size == 0:
        return math.nan, math.nan
    return float(v.mean()), float(v.std(ddof=1)) if v.size > 1 else 0.0


def _stack_mean_std(ys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    m = ys.mean(axis=0)
    s = ys.std(axis=0, ddof=1) if ys.shape[0] > 1 else np.zeros_like(m)
    return m, s


def smooth(y: np.ndarray, window: int) -> np.ndarray:
    """Trailing moving average over ``window`` samples (fewer at the start)."""
    y = np.asarray(y, dtype=float)
    if window <= 1 or y.size == 0:
        return y.copy()
    c = np.concatenate([[0.0], np.cumsum(y)])
    i = np.arange(1, y.size + 1)
    lo = np.maximum(0, i - window)
    return (c[i] - c[lo]) / (i - lo)


def common_grid(ranges, n: int = 200, points=None) -> np.ndarray:
    """Steps in the range every curve covers: ``points`` inside it (if given), else n even steps."""
    lo = max(r[0] for r in ranges)
    hi = min(r[1] for r in ranges)
    if hi < lo:
        return np.zeros(0)
    if points is not None:
        p = np.unique(np.asarray(points, dtype=float))
        return p[(p >= lo) & (p <= hi)]
    return np.linspace(lo, hi, n) if hi > lo else np.array([lo], dtype=float)


def interp_previous(x: np.ndarray, xp: np.ndarray, fp: np.ndarray) -> np.ndarray:
    """Step-wise (last value at or before x) interpolation; xp sorted, x >= xp[0]."""
    idx = np.searchsorted(xp, x, side="right") - 1
    return fp[np.clip(idx, 0, len(fp) - 1)]


def return_curves(runs: list[Run], window: int = 10, n: int = 200):
    """(grid, mean, std, per-seed) of the smoothed training episode return over physics steps."""
    cur = [(r.train["physics_step"], smooth(r.train["return"], window)) for r in runs if r.train["physics_step"].size]
    if not cur:
        return None
    grid = common_grid([(x[0], x[-1]) for x, _ in cur], n)
    ys = np.stack([np.interp(grid, x, y) for x, y in cur])
    return (grid, *_stack_mean_std(ys), ys)


def cumulative_success_curves(runs: list[Run], n: int = 200):
    """(grid, mean, std, per-seed) of the number of successful training episodes so far."""
    cur = []
    for r in runs:
        x = r.train["physics_step"]
        if x.size:
            cur.append((np.concatenate([[0.0], x]), np.concatenate([[0.0], np.cumsum(r.train["success"] > 0.5)])))
    if not cur:
        return None
    grid = common_grid([(0.0, x[-1]) for x, _ in cur], n)
    ys = np.stack([interp_previous(grid, x, y) for x, y in cur])
    return (grid, *_stack_mean_std(ys), ys)


def eval_per_checkpoint(run: Run) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(steps, success rate in [0, 1], mean final distance in m) of each evaluation of a run."""
    st = run.eval_steps()
    ps = run.eval["physics_step"]
    sr = np.array([np.mean(run.eval["success"][ps == s] > 0.5) for s in st])
    fd = np.array([np.mean(run.eval["final_distance"][ps == s]) for s in st])
    return st.astype(float), sr, fd


def eval_curves(runs: list[Run]):
    """{'success_rate', 'final_distance'}: (grid, mean, std, per-seed) over the union of the
    seeds' checkpoint steps inside their common range (linear interpolation between
    checkpoints; exact where every seed evaluated at the same steps)."""
    per = [eval_per_checkpoint(r) for r in runs if r.eval["physics_step"].size]
    if not per:
        return None
    grid = common_grid([(s[0], s[-1]) for s, _, _ in per], points=np.concatenate([s for s, _, _ in per]))
    out = {}
    for k, j in (("success_rate", 1), ("final_distance", 2)):
        ys = np.stack([np.interp(grid, p[0], p[j]) for p in per])
        out[k] = (grid, *_stack_mean_std(ys), ys)
    return out


def best_checkpoint(run: Run) -> dict | None:
    """The run's best checkpoint (select_best_checkpoint: highest success, then lower mean final
    distance, then earlier step) with aggregate()'s metrics over all its episodes, plus
    'step' and 'first_full_success' (first physics step whose eval success is 100%, or None).
    None if the run has no evaluation yet."""
    rows = run.eval_rows()
    if not rows:
        return None
    step = select_best_checkpoint(rows)
    agg = aggregate([r for r in rows if r["step"] == step])
    steps, sr, _ = eval_per_checkpoint(run)
    full = steps[sr >= 1.0]
    return {**agg, "step": int(step), "first_full_success": int(full[0]) if full.size else None}


def method_summary(runs: list[Run]) -> dict:
    """Across-seed (mean, std) of the best-checkpoint metrics of a method's runs, with the
    per-seed values. Distances in mm, success rate in %."""
    per = [(r, best_checkpoint(r)) for r in runs]
    ok = [(r, b) for r, b in per if b is not None]
    out = {"n_seeds": len(runs), "n_evaluated": len(ok), "seeds": [r.seed for r in runs],
           "budgets": sorted({r.budget_label for r in runs if r.budget is not None}),
           "per_seed": {r.seed: b for r, b in per}}
    scale = {"success_rate": 100.0, "final_distance": 1000.0}
    for k in ("success_rate", "final_distance", "peak_force", "peak_force_filtered", "torque_variation",
              "rms_acceleration", "rms_acceleration_100hz", "path_length", "completion_time"):
        out[k] = mean_std([b[k] * scale.get(k, 1.0) for _, b in ok if k in b])
    out["n_completion"] = sum(1 for _, b in ok if np.isfinite(b["completion_time"]))
    ff = [b["first_full_success"] for _, b in ok if b["first_full_success"] is not None]
    out["first_full_success"] = mean_std(ff)
    out["n_full_success"] = len(ff)
    return out


# ----------------------------------------------------------------------------------------------
# figures


def _steps_axis(ax) -> None:
    f = ScalarFormatter(useMathText=True)
    f.set_powerlimits((-3, 4))
    ax.xaxis.set_major_formatter(f)
    ax.set_xlabel("physics steps (1 kHz)")
    ax.grid(alpha=0.3)


def _band(ax, curve, action, groups, scale=1.0, marker=None):
    grid, m, s, ys = curve
    c = color(action, groups)
    n = ys.shape[0]
    ax.plot(grid, m * scale, color=c, marker=marker, ms=3, label=f"{label(action)} ({n} seed{'' if n == 1 else 's'})")
    ax.fill_between(grid, (m - s) * scale, (m + s) * scale, color=c, alpha=0.2, lw=0)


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
            _band(ax2, cc, a, groups)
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
    return fig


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
    fig.suptitle("Training endpoint distribution (final peg-tip XY error to the true goal)")
    return fig


def _circle(r_mm: float):
    from matplotlib.patches import Circle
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
        _band(ax1, ec["success_rate"], a, groups, 100.0, marker="o")
        _band(ax2, ec["final_distance"], a, groups, 1000.0, marker="o")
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
                 "mean $\\pm$ 1 std across seeds)")
    return fig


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
    return fig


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
    from matplotlib import colormaps
    cm = colormaps["tab10"] if n <= 10 else colormaps["turbo"]
    return [cm(i) if n <= 10 else cm(i / max(1, n - 1)) for i in range(n)]


def save(fig: Figure, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)
    return path


# ----------------------------------------------------------------------------------------------
# results table


def _fmt(ms: tuple[float, float], fmt: str = ".3g") -> str:
    m, s = ms
    if not np.isfinite(m):
        return "n/a"
    return f"{m:{fmt}} ± {s:{fmt}}"


def results_table(groups: dict[str, list[Run]]) -> str:
    """Markdown table, one row per method, of the across-seed mean ± std of the best-checkpoint
    metrics, and a per-seed table per method."""
    head = ("| Method | Success rate (%) | Final distance (mm) | Peak force (N) "
            "| Peak force, 100 Hz sensor low-pass (N) | Torque variation (N m) "
            "| RMS acceleration (m/s²) | RMS acceleration, 100 Hz samples (m/s²) | Path length (m) "
            "| Completion time (s) | First 100 % success (physics step) | Seeds | Budget |")
    lines = [head, "|" + "---|" * 13]
    for a, runs in groups.items():
        s = method_summary(runs)
        n_ev = s["n_evaluated"]
        ct = _fmt(s["completion_time"])
        if 0 < s["n_completion"] < n_ev:
            ct += f" ({s['n_completion']}/{n_ev} seeds)"
        if s["n_full_success"] == 0:
            ff = "never"
        else:
            ff = _fmt(s["first_full_success"], ".4g")
            if s["n_full_success"] < n_ev:
                ff += f" ({s['n_full_success']}/{n_ev} seeds; others never)"
        budget = ", ".join(s["budgets"]) or "n/a"
        seeds = f"{s['n_seeds']}" + (f" ({n_ev} evaluated)" if n_ev < s["n_seeds"] else "")
        lines.append(f"| {label(a)} | {_fmt(s['success_rate'], '.1f')} | {_fmt(s['final_distance'], '.2f')} "
                     f"| {_fmt(s['peak_force'])} | {_fmt(s['peak_force_filtered'])} | {_fmt(s['torque_variation'])} "
                     f"| {_fmt(s['rms_acceleration'])} | {_fmt(s['rms_acceleration_100hz'])} "
                     f"| {_fmt(s['path_length'])} | {ct} | {ff} | {seeds} | {budget} |")
    out = ["\n".join(lines), ""]
    for a, runs in groups.items():
        out.append(f"#### {label(a)} (`{a}`): per seed\n")
        out.append("| Seed | Best checkpoint (physics step) | Episodes | Success rate (%) | Final distance (mm) "
                   "| Peak force (N) | Peak force, 100 Hz LP (N) | Torque variation (N m) | RMS acceleration (m/s²) "
                   "| RMS acc., 100 Hz samples (m/s²) | Path length (m) "
                   "| Completion time (s) | First 100 % success | Last physics step | Run dir |")
        out.append("|" + "---|" * 15)
        for r in runs:
            b = best_checkpoint(r)
            if b is None:
                out.append(f"| {r.seed} | no evaluation yet | | | | | | | | | | | | {r.last_step:,} | `{r.path}` |")
                continue
            ct = f"{b['completion_time']:.3g}" if np.isfinite(b["completion_time"]) else "n/a"
            ff = f"{b['first_full_success']:,}" if b["first_full_success"] is not None else "never"
            out.append(f"| {r.seed} | {b['step']:,} | {b['n_episodes']} | {100 * b['success_rate']:.1f} "
                       f"| {1000 * b['final_distance']:.2f} | {b['peak_force']:.3g} "
                       f"| {b.get('peak_force_filtered', float('nan')):.3g} | {b['torque_variation']:.3g} "
                       f"| {b['rms_acceleration']:.3g} | {b.get('rms_acceleration_100hz', float('nan')):.3g} "
                       f"| {b['path_length']:.3g} | {ct} | {ff} | {r.last_step:,} "
                       f"| `{r.path}` |")
        out.append("")
    return "\n".join(out)


# ----------------------------------------------------------------------------------------------
# motion quality against the best baseline


def best_baseline(groups: dict[str, list[Run]], summaries: dict | None = None) -> str | None:
    """The best baseline: the non-``apf`` method with the highest across-seed mean best-checkpoint
    success rate, ties to the lower mean final distance (then the paper's order). None when no
    baseline has an evaluated seed."""
    summaries = summaries or {a: method_summary(r) for a, r in groups.items()}
    cand = [a for a in groups if a != "apf" and np.isfinite(summaries[a]["success_rate"][0])]
    if not cand:
        return None

    def key(a):
        fd = summaries[a]["final_distance"][0]
        return (-summaries[a]["success_rate"][0], fd if np.isfinite(fd) else math.inf)

    return min(cand, key=key)   # min() keeps the first of equal keys: groups are in the paper's order


def relative_change(value: float, reference: float) -> float:
    """(value - reference) / |reference|, as a fraction; nan when either is not finite or reference is 0."""
    if not (np.isfinite(value) and np.isfinite(reference)) or reference == 0:
        return math.nan
    return (value - reference) / abs(reference)


def _pct(x: float) -> str:
    if not np.isfinite(x):
        return "n/a"
    return f"{100 * x:+.0f} %".replace("+0 %", "±0 %").replace("-0 %", "±0 %")


def motion_vs_baseline_table(groups: dict[str, list[Run]]) -> str:
    """Markdown table, one row per method, of the relative change of the across-seed mean of each
    motion-quality metric (best checkpoint) against the best baseline (:func:`best_baseline`)."""
    summaries = {a: method_summary(r) for a, r in groups.items()}
    base = best_baseline(groups, summaries)
    if base is None:
        return "No baseline (non-PA-RL method) with an evaluation: no comparison.\n"
    b = summaries[base]
    sr, fd = b["success_rate"][0], b["final_distance"][0]
    head = "| Method | " + " | ".join(f"{t.split(' $')[0]} vs best baseline" for _, t, _ in MOTION_METRICS) + " |"
    lines = [f"Best baseline: **{label(base)}** (`{base}`; best-checkpoint success rate {sr:.1f} %, final "
             f"distance {fd:.2f} mm, means across seeds). Relative change of each method's mean "
             "best-checkpoint metric: (method - baseline) / baseline; negative = lower than the baseline "
             "(lower is smoother / gentler for all four).", "", head, "|" + "---|" * (len(MOTION_METRICS) + 1)]
    for a in groups:
        s = summaries[a]
        if a == base:
            cells = ["baseline"] * len(MOTION_METRICS)
        else:
            cells = [_pct(relative_change(s[k][0], b[k][0])) for k, _, _ in MOTION_METRICS]
        lines.append(f"| {label(a)} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
