"""Across-seed statistics of a comparison sweep (issue #18), with rliable and pandas.

What each statistic means and how it is computed: docs/statistics.md. In short:

* :func:`checkpoint_table`: one row per (method, seed, evaluation checkpoint): its x positions
  (decisions, physics steps, gradient steps, wall clock), success rate, mean final distance and the
  mean of every motion-quality metric over the checkpoint's episodes, and whether it is the seed's
  best (parl.evaluation.selection, the rule of best.pt) or last checkpoint.
* :func:`aggregate_table`: IQM and mean of the per-seed success rate (best and last checkpoint)
  with stratified-bootstrap 95 % CIs (``rliable.library.get_interval_estimates``).
* :func:`improvement_table`: probability that PA-RL (``apf``) improves on each baseline,
  ``rliable.metrics.probability_of_improvement`` with its bootstrap CI.
* :func:`curves_table`: success-rate curves against decisions, physics steps, gradient steps and
  wall clock: each seed's checkpoint curve linearly interpolated onto a shared grid, IQM and mean
  across seeds at each grid point with bootstrap CIs.
* :func:`first_full_table`: the first checkpoint at which each seed reaches 100 % success.
* :func:`motion_quality_table`: motion-quality metrics at the best and last checkpoints, mean, std
  and bootstrap CI across seeds, and the change in % against the best baseline.

pandas and rliable are imported here only (not by the training code or parl.report.load).
The bootstrap is deterministic: every estimate starts from numpy's RNG seeded with ``seed`` (rliable
draws from the global one; it is restored afterwards).
"""
from __future__ import annotations

import itertools
import math
import warnings
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from rliable import library as rly
from rliable import metrics as rlm

from parl.evaluation import registry
from parl.evaluation.selection import select_best_checkpoint
from parl.report.figures import color, save
from parl.report.load import METHOD_ORDER, PA_RL, Run, label, load
from parl.report.summary import pick_best_baseline



def motion_metrics() -> list[tuple[str, str]]:
    """(eval.csv column, table heading) of the registry's motion-quality metrics (parl.evaluation.
    registry), read at call time so a metric registered later is included. Columns absent from a
    run's eval.csv (older runs lack the filtered force and the 100 Hz acceleration) give n/a."""
    return [(m.name, m.heading) for m in registry.motion_metrics()]


# Curve x axes: checkpoint_table column, axis label.
CURVE_AXES = (("decision_step", "policy decisions"),
              ("physics_step", "physics steps (1 kHz simulated time)"),
              ("gradient_step", "gradient steps"),
              ("wall_time", "wall clock (s)"))
CHECKPOINTS = ("best", "last")
DEFAULT_REPS = 2000
DEFAULT_SEED = 0
DEFAULT_POINTS = 50


@dataclass
class Bootstrap:
    """Stratified-bootstrap settings: replications, seed of each estimate's RandomState, CI size."""

    reps: int = DEFAULT_REPS
    seed: int = DEFAULT_SEED
    ci: float = 0.95

    def estimates(self, scores, func):
        """(point estimate, (lower, upper)) of ``func`` by rliable's stratified bootstrap
        (percentile method). ``scores``: an array (runs x tasks x ...) or a tuple of arrays for
        two independent samples (probability of improvement)."""
        # rliable 1.2 draws its resampling indices from numpy's global RNG (np.random.choice), not
        # from random_state: seed it for this estimate and restore the caller's state afterwards.
        saved = np.random.get_state()
        np.random.seed(self.seed)
        try:
            with warnings.catch_warnings():   # arch: random_state is deprecated (rliable passes it)
                warnings.simplefilter("ignore", FutureWarning)
                point, ci = rly.get_interval_estimates({"k": scores}, func, method="percentile", reps=int(self.reps),
                                                       confidence_interval_size=self.ci,
                                                       random_state=np.random.RandomState(self.seed))
        finally:
            np.random.set_state(saved)
        return np.asarray(point["k"], dtype=float), np.asarray(ci["k"], dtype=float)


def iqm_and_mean(scores: np.ndarray) -> np.ndarray:
    """[IQM, mean] over all runs and tasks at each trailing index: scores (runs x tasks x ...).
    IQM is rliable.metrics.aggregate_iqm (scipy.stats.trim_mean, 25 % cut at each end) at each
    trailing index, computed by :func:`trim_mean` (vectorized: the bootstrap calls this thousands
    of times, and scipy's is slower by an order of magnitude)."""
    s = np.asarray(scores, dtype=float)
    flat = s.reshape(s.shape[0] * s.shape[1], -1)
    return np.concatenate([trim_mean(flat, 0.25), flat.mean(axis=0)])


def trim_mean(a: np.ndarray, proportiontocut: float) -> np.ndarray:
    """scipy.stats.trim_mean(a, proportiontocut, axis=0): drop int(proportiontocut * n) of the
    lowest and of the highest values along axis 0, average the rest."""
    a = np.sort(np.asarray(a, dtype=float), axis=0)
    n = a.shape[0]
    cut = int(proportiontocut * n)
    if cut >= n - cut:
        raise ValueError("proportiontocut too big")
    return a[cut:n - cut].mean(axis=0)


def _means(scores: np.ndarray) -> np.ndarray:
    return np.asarray(scores, dtype=float).mean(axis=0).ravel()


# ----------------------------------------------------------------------------------------------
# seeds and their episodes: the statistics that carry a claim (docs/statistics.md, "Claims")

ALPHA = 0.05          # a claim's test level and the interval's complement (95 %)
POWER = 0.8           # the power at which the detectable difference is read
JEFFREYS = 0.5        # pseudo-count per possible value of an outcome whose values are known
EXACT_RELABELINGS = 10_000   # permutation tests enumerate every relabeling up to this many ...
MC_RELABELINGS = 5_000       # ... else draw this many at random (the observed labeling first)
POWER_SIMULATIONS = 500      # datasets simulated per detectable difference


def _rng(seed: int, key: str) -> np.random.Generator:
    """The generator of one named estimate: its draws do not depend on which other estimates the
    caller makes, and two named things are drawn independently."""
    return np.random.default_rng([int(seed), zlib.crc32(key.encode())])


@dataclass(frozen=True)
class SeedEpisodes:
    """One condition's figure, seed by seed, as the two-level bootstrap needs it: each seed's
    episode cells (values), their observed counts, and the weights its episodes are resampled with
    (counts plus the prior), one row per seed, padded with cells of count and weight 0. `key`
    names what is drawn (the same key gives the same draws wherever it is used)."""

    key: str
    values: np.ndarray
    counts: np.ndarray
    weights: np.ndarray

    @classmethod
    def of(cls, key: str, per_seed, support=None) -> "SeedEpisodes":
        """per_seed: each seed's episode values; NaN is a figure the episode does not have (the
        completion time of a failure) and is dropped, and a seed left with none is left out.
        support: the values the outcome can take, where they are known (a success: (0, 1); the
        paired difference of two successes: (-1, 0, 1)): the cells are those values, each with half
        an episode (the Jeffreys prior) added to its count, so that a seed with no failure in 45
        episodes is not certain to have none. Without it each episode is a cell of its own (the
        episodes are resampled as they are)."""
        seeds = [v[np.isfinite(v)] for v in (np.asarray(x, dtype=float).ravel() for x in per_seed)]
        seeds = [v for v in seeds if v.size]
        if support is not None:
            sup = np.asarray(support, dtype=float)
            counts = np.array([[np.count_nonzero(v == s) for s in sup] for v in seeds], dtype=float).reshape(-1, sup.size)
            if not np.array_equal(counts.sum(1), [v.size for v in seeds]):
                raise ValueError(f"{key}: a value outside the support {sup.tolist()}")
            return cls(key, np.tile(sup, (len(seeds), 1)), counts, counts + JEFFREYS)
        width = max((v.size for v in seeds), default=0)
        values, counts = np.zeros((len(seeds), width)), np.zeros((len(seeds), width))
        for i, v in enumerate(seeds):
            values[i, :v.size], counts[i, :v.size] = v, 1.0
        return cls(key, values, counts, counts.copy())

    @property
    def n(self) -> int:
        return self.values.shape[0]

    def means(self) -> np.ndarray:
        """Each seed's mean over its episodes (the figure a seed contributes)."""
        return (self.values * self.counts).sum(1) / self.counts.sum(1)

    def draws(self, reps: int, seed: int) -> np.ndarray:
        """(reps, n) seed figures of the two-level bootstrap: n seeds drawn with replacement, then
        each drawn seed's episodes drawn with replacement, as many as it has, from its cells in
        proportion to their weights."""
        rng = _rng(seed, self.key)
        pick = rng.integers(0, self.n, size=(int(reps), self.n))
        episodes = self.counts.sum(1)[pick]
        drawn = rng.multinomial(episodes.astype(np.int64), self.weights[pick] / self.weights.sum(1)[pick][..., None])
        return (drawn * self.values[pick]).sum(-1) / episodes


def relabelings(n: int, m: int | None = None, seed: int = DEFAULT_SEED) -> np.ndarray:
    """Coefficients c of a permutation test's statistic T = c @ values, one row per relabeling,
    the observed labeling first. Two samples (m given; values: A's n seed figures, then B's m):
    every split of the n + m seeds into n and m, with coefficients 1/n and -1/m (T: the difference
    of the means). One sample (m None; values: n seed differences): every sign flip, ±1/n. All of
    them up to EXACT_RELABELINGS, else the observed one and MC_RELABELINGS drawn at random."""
    total = math.comb(n + m, n) if m is not None else 2 ** n
    size = n + (m or 0)
    rng = _rng(seed, f"relabelings {n} {m}")
    if m is None:
        if total <= EXACT_RELABELINGS:
            flips = (np.arange(total)[:, None] >> np.arange(n)) & 1
        else:
            flips = np.vstack([np.zeros(n, int), rng.integers(0, 2, size=(MC_RELABELINGS, n))])
        return (1 - 2 * flips) / n
    if total <= EXACT_RELABELINGS:
        in_a = np.zeros((total, size), dtype=bool)
        for row, members in enumerate(itertools.combinations(range(size), n)):
            in_a[row, list(members)] = True
    else:
        ranks = np.vstack([np.arange(size), np.argsort(rng.random((MC_RELABELINGS, size)), axis=1)])
        in_a = ranks < n
    return np.where(in_a, 1.0 / n, -1.0 / m)


def two_sided_p(t: np.ndarray) -> np.ndarray:
    """p of each row of t (datasets x relabelings, the observed first): the fraction of
    relabelings whose |T| reaches the observed one (a relabeling that swaps equal seeds ties it)."""
    a = np.abs(t)
    tol = 1e-9 * a.max(axis=1, keepdims=True)   # rounding of one sum in a different order
    return (a >= a[:, :1] - tol).mean(axis=1)


def detectable_difference(null: np.ndarray, shift: np.ndarray, coef: np.ndarray,
                          alpha: float = ALPHA, power: float = POWER) -> float:
    """The smallest difference d >= 0 the permutation test (coef) finds at p < alpha in a fraction
    `power` of datasets drawn with no difference (null: datasets x seeds) and d added where `shift`
    is 1; inf where no dataset can reach p < alpha (the seeds' smallest p). Bisection on d to 0.1 %,
    the same datasets at every d."""
    base, step = null @ coef.T, coef @ shift

    def detected(d: float) -> float:
        return float(np.mean(two_sided_p(base + d * step) < alpha))

    if two_sided_p((coef @ shift)[None, :])[0] >= alpha:
        return math.inf
    hi = max(float(np.abs(null).max()), 1e-12)
    for _ in range(60):
        if detected(hi) >= power:
            break
        hi *= 2
    else:
        return math.inf
    lo = 0.0
    while hi - lo > 1e-3 * hi:   # three figures: the page prints two or three
        mid = (lo + hi) / 2
        lo, hi = (lo, mid) if detected(mid) >= power else (mid, hi)
    return hi


def evidence_label(low: float, high: float, p: float, alpha: float = ALPHA) -> str:
    """established: the interval excludes 0 and p < alpha; suggestive: one of the two; open: neither."""
    votes = int(low > 0 or high < 0) + int(p < alpha)
    return ("open", "suggestive", "established")[votes]


@dataclass(frozen=True)
class Evidence:
    """What carries one claim: the difference, its two-level bootstrap interval, its permutation p,
    the smallest p the seeds allow, the difference detectable at POWER, the seeds on each side."""

    difference: float
    low: float
    high: float
    p: float
    smallest_p: float
    detectable: float
    seeds: tuple[int, ...]

    @property
    def label(self) -> str:
        return evidence_label(self.low, self.high, self.p)


def interval(a: SeedEpisodes, bs: Bootstrap) -> tuple[float, float, float]:
    """(mean over seeds, two-level bootstrap interval) of one condition's figure; NaN without seeds."""
    if not a.n:
        return math.nan, math.nan, math.nan
    lo, hi = np.quantile(a.draws(bs.reps, bs.seed).mean(1), [(1 - bs.ci) / 2, (1 + bs.ci) / 2])
    return float(a.means().mean()), float(lo), float(hi)


def evidence(a: SeedEpisodes, b: "SeedEpisodes | float", bs: Bootstrap) -> Evidence | None:
    """A - B: two conditions' seeds (unpaired: B a SeedEpisodes), or A's seeds against a value (B a
    number: a figure the paper states, or 0 where A holds per-seed paired differences). The
    interval: percentiles of the two-level bootstrap draws of the difference of the means (each
    side drawn on its own); p: the exact permutation test of the seed figures, relabeling the seeds
    between A and B (or flipping the sign of each seed's difference from B); the detectable
    difference: that test's, on datasets drawn by the same two-level bootstrap around each side's
    own mean (no difference), with the difference added to A. None where a side has no seed."""
    if not a.n or (isinstance(b, SeedEpisodes) and not b.n):
        return None
    da = a.draws(bs.reps, bs.seed)
    if isinstance(b, SeedEpisodes):
        db = b.draws(bs.reps, bs.seed)
        diff = da.mean(1) - db.mean(1)
        observed = np.concatenate([a.means(), b.means()])
        null = np.hstack([da - da.mean(), db - db.mean()])
        coef, shift, seeds = relabelings(a.n, b.n, bs.seed), np.r_[np.ones(a.n), np.zeros(b.n)], (a.n, b.n)
    else:
        diff = da.mean(1) - b
        observed, null = a.means() - b, da - da.mean()
        coef, shift, seeds = relabelings(a.n, None, bs.seed), np.ones(a.n), (a.n,)
    lo, hi = np.quantile(diff, [(1 - bs.ci) / 2, (1 + bs.ci) / 2])
    return Evidence(difference=float(observed @ coef[0]), low=float(lo), high=float(hi),
                    p=float(two_sided_p((coef @ observed)[None, :])[0]),
                    smallest_p=float(two_sided_p((coef @ shift)[None, :])[0]),
                    detectable=detectable_difference(null[:POWER_SIMULATIONS], shift, coef), seeds=seeds)


# ----------------------------------------------------------------------------------------------
# per-run, per-checkpoint table


def _wall_clock(run: Run, steps: np.ndarray) -> tuple[np.ndarray, str]:
    """Wall clock (s since the run started) of each checkpoint: eval.csv's wall_time if it has one
    (max over the checkpoint's episodes), else train.csv's wall_time at the last training row at or
    before the checkpoint's physics step (0 for an evaluation before any training row)."""
    ps = run.eval["physics_step"]
    if "wall_time" in run.eval:
        return np.array([np.nanmax(run.eval["wall_time"][ps == s]) for s in steps]), "eval.csv wall_time"
    if "wall_time" not in run.train or not run.train["physics_step"].size:
        return np.full(len(steps), np.nan), "n/a (train.csv has no wall_time)"
    tx = run.train["physics_step"]
    order = np.argsort(tx, kind="stable")
    tx, tw = tx[order], run.train["wall_time"][order]
    idx = np.searchsorted(tx, steps, side="right") - 1
    return np.where(idx >= 0, tw[np.clip(idx, 0, None)], 0.0), "train.csv wall_time, preceding row"


def ckpt_columns() -> list[str]:
    return ["method", "label", "seed", "physics_step", "decision_step", "gradient_step", "wall_time",
            "wall_time_source", "n_episodes", "success_rate", "final_distance",
            *[k for k, _ in motion_metrics()], "safety_stop_rate", "is_best", "is_last", "run_dir"]


def run_checkpoints(run: Run) -> pd.DataFrame:
    """One row per evaluation checkpoint of a run (empty frame with the columns if none)."""
    ev = run.eval
    ps = ev["physics_step"]
    steps = np.unique(ps)
    cols = ckpt_columns()
    if not steps.size:
        return pd.DataFrame(columns=cols)
    best = select_best_checkpoint(run.eval_rows())
    wall, source = _wall_clock(run, steps)
    rows = []
    for s, w in zip(steps, wall):
        m = ps == s
        r = {"method": run.action, "label": run.label, "seed": run.seed, "physics_step": int(s)}
        for k in ("decision_step", "gradient_step"):
            r[k] = float(np.nanmax(ev[k][m])) if k in ev and np.isfinite(ev[k][m]).any() else math.nan
        r["wall_time"] = float(w)
        r["wall_time_source"] = source
        r["n_episodes"] = int(m.sum())
        r["success_rate"] = float(np.mean(ev["success"][m] > 0.5))
        r["final_distance"] = float(np.mean(ev["final_distance"][m]))
        for k, _ in motion_metrics():
            r[k] = float(np.mean(ev[k][m])) if k in ev else math.nan
        # fraction of the checkpoint's episodes stopped by the simulator's guards (eval.csv sim_error)
        r["safety_stop_rate"] = float(np.mean(ev["sim_error"][m] > 0.5)) if "sim_error" in ev else math.nan
        r["is_best"] = bool(int(s) == best)
        r["is_last"] = bool(s == steps[-1])
        r["run_dir"] = str(run.path)
        rows.append(r)
    return pd.DataFrame(rows, columns=cols)


def checkpoint_table(groups: dict[str, list[Run]]) -> pd.DataFrame:
    """run_checkpoints of every run, methods in the paper's order, seeds ascending."""
    frames = [run_checkpoints(r) for rs in groups.values() for r in rs]
    frames = [f for f in frames if len(f)]
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=ckpt_columns())


def selected(ckpt: pd.DataFrame, which: str) -> pd.DataFrame:
    """Each seed's best (``which='best'``) or last checkpoint row."""
    if which not in CHECKPOINTS:
        raise ValueError(f"which must be one of {CHECKPOINTS}, got {which!r}")
    return ckpt[ckpt[f"is_{which}"].astype(bool)]


# ----------------------------------------------------------------------------------------------
# aggregate success, probability of improvement


def _note_seeds(n: int) -> str:
    if n == 0:
        return "no evaluated seed"
    if n == 1:
        return "1 seed: the CI is the point estimate (nothing to resample)"
    return ""


def aggregate_table(groups, ckpt: pd.DataFrame, bs: Bootstrap) -> pd.DataFrame:
    """IQM and mean (in %) of the per-seed success rate at the best and at the last checkpoint,
    with stratified-bootstrap CIs; one row per (method, checkpoint, statistic)."""
    rows = []
    for a, runs in groups.items():
        for which in CHECKPOINTS:
            sel = selected(ckpt, which)
            v = sel.loc[sel["method"] == a, "success_rate"].to_numpy(float)
            fd = sel.loc[sel["method"] == a, "final_distance"].to_numpy(float)
            if v.size:
                pt, ci = bs.estimates(v[:, None], iqm_and_mean)
            for i, stat in enumerate(("IQM", "mean")):
                rows.append({"method": a, "label": label(a), "checkpoint": which, "statistic": stat,
                             "success_pct": 100 * pt[i] if v.size else math.nan,
                             "ci_low_pct": 100 * ci[0, i] if v.size else math.nan,
                             "ci_high_pct": 100 * ci[1, i] if v.size else math.nan,
                             "final_distance_mm": 1000 * fd.mean() if fd.size else math.nan,
                             "n_seeds": int(v.size), "n_runs": len(runs),
                             "seeds": " ".join(str(s) for s in sel.loc[sel["method"] == a, "seed"]),
                             "note": _note_seeds(v.size)})
    return pd.DataFrame(rows, columns=["method", "label", "checkpoint", "statistic", "success_pct", "ci_low_pct",
                                       "ci_high_pct", "final_distance_mm", "n_seeds", "n_runs", "seeds", "note"])


def best_baseline(agg: pd.DataFrame) -> str | None:
    """The best baseline by parl.report.summary.pick_best_baseline (the one rule), from the IQM
    best-checkpoint success rate and mean best-checkpoint final distance rows of `agg`."""
    t = agg[(agg["checkpoint"] == "best") & (agg["statistic"] == "IQM") & (agg["n_seeds"] > 0)]
    return pick_best_baseline((r.method, r.success_pct, r.final_distance_mm) for r in t.itertuples())


def improvement_table(groups, ckpt: pd.DataFrame, bs: Bootstrap) -> pd.DataFrame:
    """P(PA-RL > baseline) of the per-seed success rate, best and last checkpoint, with CIs:
    rliable's probability_of_improvement (Mann-Whitney U / (n_x n_y), ties count 1/2) and its
    stratified independent bootstrap over both methods' seeds."""
    cols = ["method", "label", "baseline", "baseline_label", "checkpoint", "probability", "ci_low", "ci_high",
            "n_seeds", "n_seeds_baseline", "note"]
    rows = []
    if PA_RL not in groups:
        return pd.DataFrame(rows, columns=cols)
    for b in groups:
        if b == PA_RL:
            continue
        for which in CHECKPOINTS:
            sel = selected(ckpt, which)
            x = sel.loc[sel["method"] == PA_RL, "success_rate"].to_numpy(float)[:, None]
            y = sel.loc[sel["method"] == b, "success_rate"].to_numpy(float)[:, None]
            r = {"method": PA_RL, "label": label(PA_RL), "baseline": b, "baseline_label": label(b),
                 "checkpoint": which, "n_seeds": len(x), "n_seeds_baseline": len(y)}
            if len(x) and len(y):
                pt, ci = bs.estimates((x, y), rlm.probability_of_improvement)
                r.update(probability=float(pt), ci_low=float(ci[0].ravel()[0]), ci_high=float(ci[1].ravel()[0]))
                r["note"] = "1 seed on a side: the CI resamples only the other" if min(len(x), len(y)) == 1 else ""
                if len(x) == 1 and len(y) == 1:
                    r["note"] = "1 seed each: the CI is the point estimate"
            else:
                r.update(probability=math.nan, ci_low=math.nan, ci_high=math.nan,
                         note=f"no evaluated seed of {label(PA_RL) if not len(x) else label(b)}")
            rows.append(r)
    return pd.DataFrame(rows, columns=cols)


# ----------------------------------------------------------------------------------------------
# curves


def interpolate_onto(x: np.ndarray, y: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Linear interpolation of one seed's checkpoint curve (x, y) onto ``grid``; checkpoints that
    share an x (e.g. gradient step 0 during warm-up) keep the last of them."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    order = np.argsort(x, kind="stable")
    x, y = x[order], y[order]
    last = np.r_[x[1:] != x[:-1], True]
    return np.interp(grid, x[last], y[last])


def curve_grid(ranges, n_points: int) -> np.ndarray:
    """n_points evenly spaced over the x range every seed covers (one point if it is a single x)."""
    lo, hi = max(r[0] for r in ranges), min(r[1] for r in ranges)
    if hi < lo:
        return np.zeros(0)
    return np.linspace(lo, hi, n_points) if hi > lo else np.array([lo])


def curves_table(groups, ckpt: pd.DataFrame, x: str, bs: Bootstrap, n_points: int = DEFAULT_POINTS) -> pd.DataFrame:
    """Success-rate curve (in %) of each method against ``x`` (a checkpoint_table column): IQM and
    mean across seeds with bootstrap CIs at each point of the method's shared grid."""
    cols = ["method", "label", "x", "x_value", "n_seeds", "iqm_pct", "iqm_low_pct", "iqm_high_pct",
            "mean_pct", "mean_low_pct", "mean_high_pct"]
    rows = []
    for a in groups:
        per = []
        for _, g in ckpt[ckpt["method"] == a].groupby("seed", sort=True):
            g = g[np.isfinite(g[x].to_numpy(float))] if x in g else g.iloc[:0]
            if len(g):
                per.append((g[x].to_numpy(float), g["success_rate"].to_numpy(float)))
        if not per:
            continue
        grid = curve_grid([(px.min(), px.max()) for px, _ in per], n_points)
        if not grid.size:
            continue
        ys = np.stack([interpolate_onto(px, py, grid) for px, py in per])      # seeds x points
        pt, ci = bs.estimates(ys[:, None, :], iqm_and_mean)
        n = grid.size
        for j, gx in enumerate(grid):
            rows.append({"method": a, "label": label(a), "x": x, "x_value": float(gx), "n_seeds": len(per),
                         "iqm_pct": 100 * pt[j], "iqm_low_pct": 100 * ci[0, j], "iqm_high_pct": 100 * ci[1, j],
                         "mean_pct": 100 * pt[n + j], "mean_low_pct": 100 * ci[0, n + j],
                         "mean_high_pct": 100 * ci[1, n + j]})
    return pd.DataFrame(rows, columns=cols)


# ----------------------------------------------------------------------------------------------
# first 100 %


def first_full_table(groups, ckpt: pd.DataFrame) -> pd.DataFrame:
    """Per seed: the first checkpoint (in physics steps) whose success rate is 100 %, with its
    decisions, physics steps, gradient steps and wall clock; ``reached`` False and NaN when never."""
    cols = ["method", "label", "seed", "reached", "decision_step", "physics_step", "gradient_step", "wall_time",
            "n_checkpoints"]
    rows = []
    for a, runs in groups.items():
        for r in runs:
            g = ckpt[(ckpt["method"] == a) & (ckpt["seed"] == r.seed)].sort_values("physics_step")
            full = g[g["success_rate"] >= 1.0]
            row = {"method": a, "label": label(a), "seed": r.seed, "reached": bool(len(full)),
                   "n_checkpoints": len(g)}
            for k in ("decision_step", "physics_step", "gradient_step", "wall_time"):
                row[k] = float(full.iloc[0][k]) if len(full) and k in full else math.nan
            rows.append(row)
    return pd.DataFrame(rows, columns=cols)


# ----------------------------------------------------------------------------------------------
# motion quality


def relative_change_pct(value: float, reference: float) -> float:
    """100 (value - reference) / |reference|: negative = lower than the reference (the paper's
    "reduced by 55.4 %" is -55.4). NaN when either is not finite or the reference is 0."""
    if not (np.isfinite(value) and np.isfinite(reference)) or reference == 0:
        return math.nan
    return 100.0 * (value - reference) / abs(reference)


def motion_quality_table(groups, ckpt: pd.DataFrame, bs: Bootstrap, baseline: str | None) -> pd.DataFrame:
    """One row per (method, checkpoint, metric): across-seed mean, std (ddof=1), bootstrap CI of
    the mean of the per-seed checkpoint means, and the change of the mean vs ``baseline`` in %."""
    cols = ["method", "label", "checkpoint", "metric", "metric_label", "mean", "std", "ci_low", "ci_high",
            "n_seeds", "best_baseline", "change_vs_best_baseline_pct", "note"]
    rows = []
    for which in CHECKPOINTS:
        sel = selected(ckpt, which)
        for a in groups:
            s = sel[sel["method"] == a]
            for k, lab in motion_metrics():
                v = s[k].to_numpy(float) if k in s else np.zeros(0)
                v = v[np.isfinite(v)]
                r = {"method": a, "label": label(a), "checkpoint": which, "metric": k, "metric_label": lab,
                     "n_seeds": int(v.size), "best_baseline": baseline or ""}
                if v.size:
                    pt, ci = bs.estimates(v[:, None], _means)
                    r.update(mean=float(pt[0]), std=float(v.std(ddof=1)) if v.size > 1 else 0.0,
                             ci_low=float(ci[0, 0]), ci_high=float(ci[1, 0]), note=_note_seeds(v.size))
                    if v.size < len(s):
                        r["note"] = f"{v.size}/{len(s)} seeds have {k}"
                else:
                    r.update(mean=math.nan, std=math.nan, ci_low=math.nan, ci_high=math.nan,
                             note="no evaluated seed" if not len(s) else f"eval.csv has no {k} column")
                rows.append(r)
    df = pd.DataFrame(rows, columns=cols)
    if baseline is not None:
        ref = df[df["method"] == baseline].set_index(["checkpoint", "metric"])["mean"]
        df["change_vs_best_baseline_pct"] = [relative_change_pct(m, ref.get((c, k), math.nan))
                                             for m, c, k in zip(df["mean"], df["checkpoint"], df["metric"])]
    return df


# ----------------------------------------------------------------------------------------------
# all of it


@dataclass
class Statistics:
    """Every table of the statistics report (pandas DataFrames) and the settings that made them."""

    bootstrap: Bootstrap
    n_points: int
    checkpoints: pd.DataFrame
    aggregate: pd.DataFrame
    improvement: pd.DataFrame
    first_100: pd.DataFrame
    motion_quality: pd.DataFrame
    curves: dict[str, pd.DataFrame]
    best_baseline: str | None
    notes: list[str] = field(default_factory=list)


def compute(groups: dict[str, list[Run]], reps: int = DEFAULT_REPS, seed: int = DEFAULT_SEED,
            n_points: int = DEFAULT_POINTS, ci: float = 0.95) -> Statistics:
    """All statistics of loaded runs ({action: [Run, ...]}, from parl.report.load)."""
    bs = Bootstrap(reps=reps, seed=seed, ci=ci)
    ckpt = checkpoint_table(groups)
    agg = aggregate_table(groups, ckpt, bs)
    base = best_baseline(agg)
    notes = []
    for a, runs in groups.items():
        n = int((ckpt["method"] == a).groupby(ckpt["seed"]).any().sum()) if len(ckpt) else 0
        if n == 0:
            notes.append(f"{label(a)}: no evaluation rows in any of its {len(runs)} run(s): n/a everywhere.")
        elif n == 1:
            notes.append(f"{label(a)}: one evaluated seed: its confidence intervals are the point estimate.")
        elif n < len(runs):
            notes.append(f"{label(a)}: {n} of {len(runs)} runs have evaluation rows.")
        s = ckpt[ckpt["method"] == a]
        if len(s) and float(s["success_rate"].max()) == 0.0:
            notes.append(f"{label(a)}: 0 % success at every checkpoint of every seed.")
    if PA_RL not in groups:
        notes.append("No PA-RL (apf) runs: no probability of improvement.")
    curves = {x: curves_table(groups, ckpt, x, bs, n_points) for x, _ in CURVE_AXES}
    for x, lab in CURVE_AXES:
        missing = [label(a) for a in groups if a not in set(curves[x]["method"])]
        if missing:
            notes.append(f"Curve against {lab}: n/a for {', '.join(missing)} (no {x} recorded).")
    src = sorted(set(ckpt["wall_time_source"])) if "wall_time_source" in ckpt else []
    if src:
        notes.append("Wall clock of a checkpoint from: " + "; ".join(src) + ".")
    return Statistics(bootstrap=bs, n_points=n_points, checkpoints=ckpt, aggregate=agg,
                      improvement=improvement_table(groups, ckpt, bs), first_100=first_full_table(groups, ckpt),
                      motion_quality=motion_quality_table(groups, ckpt, bs, base), curves=curves,
                      best_baseline=base, notes=notes)


def from_paths(paths, duplicates: str = "error", **kw) -> Statistics:
    """compute() of the runs found below ``paths`` (load + compute in one call; the notebooks load
    and call compute themselves)."""
    return compute(load(paths, duplicates=duplicates), **kw)


# ----------------------------------------------------------------------------------------------
# figure


LOG_SPAN = 20.0   # methods whose curves end this many times apart on an axis get a log x axis


def wide_span(curves: pd.DataFrame) -> bool:
    """Whether the methods' curves on one x axis end more than LOG_SPAN times apart: on a linear
    axis the shorter ones would be squeezed against 0."""
    if not len(curves):
        return False
    ends = curves.groupby("method")["x_value"].max()
    ends = ends[ends > 0]
    return len(ends) > 1 and ends.max() > LOG_SPAN * ends.min()


def fig_curves(st: Statistics, statistic: str = "iqm") -> Figure:
    """Success rate (%) against decisions, physics steps, gradient steps and wall clock: the
    across-seed IQM (or mean) and its bootstrap CI band per method."""
    if statistic not in ("iqm", "mean"):
        raise ValueError("statistic must be 'iqm' or 'mean'")
    fig = Figure(figsize=(16, 4.0), layout="constrained")
    axes = fig.subplots(1, len(CURVE_AXES), sharey=True)
    methods = list(dict.fromkeys(st.checkpoints["method"])) if len(st.checkpoints) else []
    for ax, (x, lab) in zip(axes, CURVE_AXES):
        c = st.curves[x]
        log_x = wide_span(c)
        if log_x:
            c = c[c["x_value"] > 0]
        for a in methods:
            d = c[c["method"] == a]
            if not len(d):
                continue
            col = color(a, methods)
            n = int(d["n_seeds"].iloc[0])
            ax.plot(d["x_value"], d[f"{statistic}_pct"], color=col, label=f"{label(a)} ({n} seed{'s' * (n != 1)})")
            ax.fill_between(d["x_value"], d[f"{statistic}_low_pct"], d[f"{statistic}_high_pct"], color=col,
                            alpha=0.2, lw=0)
        if not len(c):
            ax.text(0.5, 0.5, f"no {x} recorded", ha="center", va="center", transform=ax.transAxes, color="0.4")
        else:
            ax.legend(fontsize=8)
        if log_x:    # e.g. equal simulated time: PA-RL's decisions are 1/125 of a baseline's
            ax.set_xscale("log")
            ax.set_xlabel(f"{lab}, log scale (the start, at 0, not shown)")
        else:
            ax.set_xlabel(lab)
            ax.ticklabel_format(axis="x", style="sci", scilimits=(-3, 4), useMathText=True)
        ax.grid(alpha=0.3)
        ax.set_ylim(-3, 103)
    axes[0].set_ylabel(f"eval success rate, {'IQM' if statistic == 'iqm' else 'mean'} across seeds (%)")
    b = st.bootstrap
    fig.suptitle(f"Evaluation success rate ({'IQM' if statistic == 'iqm' else 'mean'} across seeds, band: "
                 f"{100 * b.ci:.0f} % stratified-bootstrap CI, {b.reps} reps, seed {b.seed})")
    return fig


# ----------------------------------------------------------------------------------------------
# markdown and CSVs


def _num(v, fmt=".3g", na="n/a") -> str:
    try:
        v = float(v)
    except (TypeError, ValueError):
        return na
    return f"{v:{fmt}}" if np.isfinite(v) else na


def _ci(v, lo, hi, fmt=".3g") -> str:
    if not np.isfinite(float(v)):
        return "n/a"
    return f"{_num(v, fmt)} [{_num(lo, fmt)}, {_num(hi, fmt)}]"


def _md(head, rows) -> str:
    return "\n".join(["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
                     + ["| " + " | ".join(map(str, r)) + " |" for r in rows]) + "\n"


def _pct_change(v) -> str:
    v = float(v)
    return "n/a" if not np.isfinite(v) else f"{v:+.1f} %"


def markdown(st: Statistics, figure: str | None = "success_curves.png") -> str:
    b = st.bootstrap
    ci = f"{100 * b.ci:.0f} % CI"
    out = ["# Statistics", "",
           f"Across-seed statistics with rliable: stratified bootstrap (percentile), {b.reps} replications, "
           f"numpy RNG seeded {b.seed} for every estimate, {ci}. IQM: 25 % trimmed mean (with 3 seeds it trims "
           "nothing and equals the mean). Best checkpoint per seed: parl.evaluation.selection (highest success, "
           "then lower mean final distance, then earlier). Definitions: docs/statistics.md.", ""]
    a = st.aggregate
    out += ["## Success rate: IQM and mean across seeds", ""]
    rows = []
    for m in dict.fromkeys(a["method"]):
        cells = [label(m)]
        for which in CHECKPOINTS:
            for stat in ("IQM", "mean"):
                r = a[(a["method"] == m) & (a["checkpoint"] == which) & (a["statistic"] == stat)].iloc[0]
                cells.append(_ci(r.success_pct, r.ci_low_pct, r.ci_high_pct, ".1f"))
        r0 = a[a["method"] == m].iloc[0]
        cells += [f"{r0.n_seeds}/{r0.n_runs}", r0.note or ""]
        rows.append(cells)
    out += [_md(["Method", f"IQM success, best ckpt (%) [{ci}]", f"Mean success, best ckpt (%) [{ci}]",
                 f"IQM success, last ckpt (%) [{ci}]", f"Mean success, last ckpt (%) [{ci}]",
                 "Evaluated seeds / runs", "Note"], rows)]
    base = st.best_baseline
    out += [f"Best baseline (highest IQM best-checkpoint success, ties: lower mean final distance, then the "
            f"paper's order): **{label(base) if base else 'none'}**.", ""]

    out += ["## Probability that PA-RL improves on each baseline", ""]
    imp = st.improvement
    if not len(imp):
        out += ["n/a: no PA-RL (apf) runs or no baseline.", ""]
    else:
        rows = []
        for bl in dict.fromkeys(imp["baseline"]):
            cells = [label(bl)]
            for which in CHECKPOINTS:
                r = imp[(imp["baseline"] == bl) & (imp["checkpoint"] == which)].iloc[0]
                cells.append(_ci(r.probability, r.ci_low, r.ci_high, ".2f"))
            cells += [f"{r.n_seeds} vs {r.n_seeds_baseline}", r.note or ""]
            rows.append(cells)
        out += ["P(PA-RL > baseline) of the per-seed success rate (ties count 1/2; 0.5 = no difference).", "",
                _md(["Baseline", f"P(improvement), best ckpt [{ci}]", f"P(improvement), last ckpt [{ci}]",
                     "Seeds (PA-RL vs baseline)", "Note"], rows)]

    out += ["## First decision at which each seed reaches 100 % success", ""]
    f = st.first_100
    rows = []
    for r in f.itertuples():
        if r.reached:
            rows.append([r.label, r.seed, _num(r.decision_step, ",.0f"), _num(r.physics_step, ",.0f"),
                         _num(r.gradient_step, ",.0f"), _num(r.wall_time, ",.0f"), r.n_checkpoints])
        elif r.n_checkpoints == 0:
            rows.append([r.label, r.seed, *["n/a (no evaluation)"] * 4, 0])
        else:
            rows.append([r.label, r.seed, "never", "never", "never", "never", r.n_checkpoints])
    out += [_md(["Method", "Seed", "Decisions", "Physics steps", "Gradient steps", "Wall clock (s)",
                 "Checkpoints evaluated"], rows)]
    summ = [f"{label(m)}: {int(g['reached'].sum())}/{int((g['n_checkpoints'] > 0).sum())} evaluated seeds"
            for m, g in f.groupby("method", sort=False)]
    out += ["Seeds reaching 100 %: " + "; ".join(summ) + ".", ""]

    mq = st.motion_quality
    for which in CHECKPOINTS:
        out += [f"## Motion quality at each seed's {which} checkpoint", "",
                f"Across-seed mean [{ci} of the mean] (± sample std); each seed's value is the mean over all "
                "episodes of its checkpoint. Change vs best baseline"
                f" ({label(base) if base else 'none'}): 100 (method - baseline) / baseline, negative = lower.", ""]
        rows = []
        for m in dict.fromkeys(mq["method"]):
            d = mq[(mq["method"] == m) & (mq["checkpoint"] == which)]
            cells = [label(m)]
            for k, _ in motion_metrics():
                r = d[d["metric"] == k].iloc[0]
                cells.append("n/a" if not np.isfinite(r["mean"]) else
                             f"{_ci(r['mean'], r.ci_low, r.ci_high)} (± {_num(r['std'])})")
            rows.append(cells)
        out += [_md(["Method", *[lab for _, lab in motion_metrics()]], rows)]
        if base is not None:
            rows = []
            for m in dict.fromkeys(mq["method"]):
                d = mq[(mq["method"] == m) & (mq["checkpoint"] == which)]
                rows.append([label(m)] + ["baseline" if m == base else
                                          _pct_change(d[d["metric"] == k].iloc[0].change_vs_best_baseline_pct)
                                          for k, _ in motion_metrics()])
            out += [_md(["Method", *[f"{lab.split(' (')[0]}: change vs {label(base)}" for _, lab in motion_metrics()]],
                        rows)]

    out += ["## Success-rate curves", "",
            f"Each seed's per-checkpoint success rate, linearly interpolated onto {st.n_points} evenly spaced points "
            "over the x range all its method's seeds cover; IQM and mean across seeds at each point with "
            f"bootstrap {ci}s. Tables: `curves_<x>.csv`.", ""]
    if figure:
        out += [f"![success-rate curves]({figure})", ""]
    if st.notes:
        out += ["## Notes", ""] + [f"- {n}" for n in st.notes] + [""]
    return "\n".join(out)


def write(st: Statistics, out) -> Path:
    """statistics.md, aggregate.csv, improvement.csv, first_100.csv, motion_quality.csv,
    checkpoints.csv, curves_<x>.csv and success_curves.png into ``out``; returns statistics.md."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    st.aggregate.to_csv(out / "aggregate.csv", index=False)
    st.improvement.to_csv(out / "improvement.csv", index=False)
    st.first_100.to_csv(out / "first_100.csv", index=False)
    st.motion_quality.to_csv(out / "motion_quality.csv", index=False)
    st.checkpoints.to_csv(out / "checkpoints.csv", index=False)
    for x, c in st.curves.items():
        c.to_csv(out / f"curves_{x}.csv", index=False)
    save(fig_curves(st), out / "success_curves.png")
    path = out / "statistics.md"
    path.write_text(markdown(st))
    return path


__all__ = ["Bootstrap", "CHECKPOINTS", "CURVE_AXES", "motion_metrics", "METHOD_ORDER", "Statistics",
           "aggregate_table", "best_baseline", "checkpoint_table", "compute", "curves_table", "fig_curves",
           "first_full_table", "from_paths", "improvement_table", "interpolate_onto", "iqm_and_mean", "markdown",
           "motion_quality_table", "relative_change_pct", "write"]
