"""Discover training run dirs and read their outputs (train.csv, eval.csv, config.yaml, trajectories).

A run dir is any directory holding both ``config.yaml`` and ``train.csv`` (what
``parl.training.loop.train`` writes); it is found at any depth below the given paths, so a
single run, a multirun sweep (``outputs/multirun/<date>/<overrides>/``, e.g. ``action=apf,seed=0``) or the whole
``outputs/`` tree can be passed. The columns are the training loop's (parl.csv_schema);
train.csv/eval.csv written before its optional columns existed load too. Runs are grouped by
action interface (``action.name`` in config.yaml) and seed (``seed``), methods in the paper's order.

Only numpy, PyYAML (a dependency of omegaconf), the csv module and parl.csv_schema (plain
lists of column names) are used.
"""
from __future__ import annotations

import csv
import math
import sys
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import yaml

from parl.csv_schema import REQUIRED_EVAL_COLUMNS, REQUIRED_TRAIN_COLUMNS
from parl.evaluation.registry import use as use_metrics

# The paper's methods, in its order, with its labels; any other action name sorts after them.
METHOD_ORDER = ("apf", "tcp_vel", "tcp_pose", "vices")
METHOD_LABELS = {"apf": "PA-RL", "tcp_vel": "TCP-Vel", "tcp_pose": "TCP-Pose", "vices": "VICES"}
PA_RL = "apf"   # the method every comparison sets against the others


class ReportError(Exception):
    """A problem with the inputs (no run dir, missing column, unreadable file): the CLI exits 2."""


VARIANT_SEP = "+"   # a method name "<action>+<variant>" groups runs of an action under another setting


def label(action: str) -> str:
    base, sep, variant = action.partition(VARIANT_SEP)
    return METHOD_LABELS.get(base, base) + (f" ({variant})" if sep else "")


def method_sort_key(action: str) -> tuple[int, str, str]:
    """The paper's order, each variant right after its action, unknown actions last."""
    base, _, variant = action.partition(VARIANT_SEP)
    return ((METHOD_ORDER.index(base), "", variant) if base in METHOD_ORDER
            else (len(METHOD_ORDER), base, variant))


def _parse(v: str) -> float:
    s = v.strip()
    if s == "" or s.lower() == "nan":
        return math.nan
    if s in ("True", "true"):
        return 1.0
    if s in ("False", "false"):
        return 0.0
    return float(s)


def read_csv(path: Path, required: tuple[str, ...]) -> dict[str, np.ndarray]:
    """Columns of a numeric CSV as float arrays (True/False -> 1/0, empty or nan -> NaN).

    Raises ReportError naming the file when it lacks a column of ``required`` or a row is
    malformed. A torn last line (fewer fields than the header: the run is still writing, or was
    killed mid-row) is dropped with a warning.
    """
    path = Path(path)
    try:
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
    except OSError as e:
        raise ReportError(f"{path}: cannot read: {e}") from e
    if not rows:
        raise ReportError(f"{path}: empty file (no header)")
    header = [h.strip() for h in rows[0]]
    missing = [c for c in required if c not in header]
    if missing:
        raise ReportError(f"{path}: missing column(s) {', '.join(missing)} (has: {', '.join(header)})")
    body = rows[1:]
    if body and len(body[-1]) < len(header):
        print(f"parl.report: warning: {path}: dropping incomplete last row", file=sys.stderr)
        body = body[:-1]
    cols: dict[str, list[float]] = {h: [] for h in header}
    for i, r in enumerate(body, start=2):
        if len(r) != len(header):
            raise ReportError(f"{path}: line {i} has {len(r)} fields, header has {len(header)}")
        for h, v in zip(header, r):
            try:
                cols[h].append(_parse(v))
            except ValueError as e:
                raise ReportError(f"{path}: line {i}, column {h}: not a number: {v!r}") from e
    return {h: np.asarray(v, dtype=float) for h, v in cols.items()}


@dataclass
class Run:
    """One training run dir: config, train rows and eval rows (column arrays)."""

    path: Path
    config: dict
    action: str
    seed: int
    train: dict[str, np.ndarray]
    eval: dict[str, np.ndarray]
    _traj_cache: dict = field(default_factory=dict, repr=False)

    @property
    def label(self) -> str:
        return label(self.action)

    @property
    def budget(self) -> int | None:
        """budget.amount (in budget_unit); older configs: budget_physics_steps."""
        b = self.config.get("budget")
        if isinstance(b, dict):
            return None if b.get("amount") is None else int(b["amount"])
        b = self.config.get("budget_physics_steps")
        return None if b is None else int(b)

    @property
    def budget_unit(self) -> str:
        """'decisions' or 'physics_steps' (configs older than budget.unit: 'physics_steps')."""
        b = self.config.get("budget")
        return str(b.get("unit", "physics_steps")) if isinstance(b, dict) else "physics_steps"

    @property
    def budget_label(self) -> str | None:
        return None if self.budget is None else f"{self.budget:,} {self.budget_unit.replace('_', ' ')}"

    @property
    def last_step(self) -> int:
        steps = [a.max() for a in (self.train["physics_step"], self.eval["physics_step"]) if a.size]
        return int(max(steps)) if steps else 0

    @property
    def success_lateral_tol(self) -> float | None:
        """Success lateral tolerance (m) of the run's task config, if recorded."""
        try:
            return float(self.config["env"]["task"]["success_lateral_tol"])
        except (KeyError, TypeError):
            return None

    def eval_rows(self) -> list[dict[str, float]]:
        """Per-episode eval rows as dicts, with 'step' = physics_step (for select_best_checkpoint)."""
        keys = list(self.eval)
        n = self.eval["physics_step"].size
        rows = [{k: float(self.eval[k][i]) for k in keys} for i in range(n)]
        for r in rows:
            r["step"] = int(r["physics_step"])
        return rows

    def eval_steps(self) -> np.ndarray:
        return np.unique(self.eval["physics_step"]).astype(np.int64)

    def trajectory_path(self, step: int) -> Path:
        return self.path / "trajectories" / f"eval_{int(step):09d}.npz"

    def trajectory(self, step: int) -> dict[str, np.ndarray]:
        """The saved evaluation trajectories of checkpoint ``step`` (arrays of the npz)."""
        step = int(step)
        if step not in self._traj_cache:
            p = self.trajectory_path(step)
            if not p.is_file():
                raise ReportError(f"{p}: no trajectory file for checkpoint {step}")
            try:
                with np.load(p) as d:
                    self._traj_cache[step] = {k: d[k] for k in d.files}
            except (OSError, ValueError) as e:
                raise ReportError(f"{p}: cannot read: {e}") from e
            need = ("pos", "episode", "goal", "grid_mm")
            missing = [k for k in need if k not in self._traj_cache[step]]
            if missing:
                raise ReportError(f"{p}: missing array(s) {', '.join(missing)}")
        return self._traj_cache[step]


def is_run_dir(p: Path) -> bool:
    return (p / "config.yaml").is_file() and (p / "train.csv").is_file()


def find_run_dirs(paths) -> list[Path]:
    """Run dirs at or below each path (sorted, deduplicated). ReportError if a path does not
    exist or nothing is found."""
    found: set[Path] = set()
    for p in map(Path, paths):
        if not p.exists():
            raise ReportError(f"{p}: no such file or directory")
        if p.is_file():
            p = p.parent
        if is_run_dir(p):
            found.add(p.resolve())
        for cfg in p.rglob("config.yaml"):
            if is_run_dir(cfg.parent):
                found.add(cfg.parent.resolve())
    if not found:
        raise ReportError(f"no run dir (a directory with config.yaml and train.csv) under: "
                          f"{', '.join(str(p) for p in paths)}")
    return sorted(found)


def _drop_incomplete_last_checkpoint(path: Path, ev: dict[str, np.ndarray], expected: int | None):
    """A run still writing its eval rows may show a last checkpoint with fewer episodes."""
    if not ev["physics_step"].size or not expected:
        return ev
    last = ev["physics_step"].max()
    m = ev["physics_step"] == last
    if m.sum() < expected:
        print(f"parl.report: warning: {path}: last checkpoint {int(last)} has {int(m.sum())} of {expected} "
              f"episodes; ignored", file=sys.stderr)
        ev = {k: v[~m] for k, v in ev.items()}
    return ev


def load_run(path) -> Run:
    path = Path(path)
    cfg_path = path / "config.yaml"
    try:
        cfg = yaml.safe_load(cfg_path.read_text())
    except (OSError, yaml.YAMLError) as e:
        raise ReportError(f"{cfg_path}: cannot read: {e}") from e
    if not isinstance(cfg, dict):
        raise ReportError(f"{cfg_path}: not a mapping")
    try:
        action = str(cfg["action"]["name"])
    except (KeyError, TypeError):
        raise ReportError(f"{cfg_path}: no action.name") from None
    if "seed" not in cfg:
        raise ReportError(f"{cfg_path}: no seed")
    seed = int(cfg["seed"])
    try:   # the metric plugins the run computed (eval.metrics): registered, so their columns are read
        use_metrics((cfg.get("eval") or {}).get("metrics") or [], field=f"{cfg_path}: eval.metrics")
    except ValueError as e:
        raise ReportError(str(e)) from None
    train = read_csv(path / "train.csv", REQUIRED_TRAIN_COLUMNS)
    ev_path = path / "eval.csv"
    if ev_path.is_file():
        ev = read_csv(ev_path, REQUIRED_EVAL_COLUMNS)
    else:  # a run killed before its first evaluation
        ev = {c: np.zeros(0) for c in REQUIRED_EVAL_COLUMNS}
    expected = None
    try:
        expected = len(cfg["eval"]["grid_mm"]) ** 2 * int(cfg["eval"]["trials"])
    except (KeyError, TypeError):
        pass
    ev = _drop_incomplete_last_checkpoint(ev_path, ev, expected)
    return Run(path=path, config=cfg, action=action, seed=seed, train=train, eval=ev)


def group_runs(runs, duplicates: str = "error") -> dict[str, list[Run]]:
    """{method: [runs sorted by seed]}, methods in the paper's order, unknown names after. A method
    is the run's action (or "<action>+<variant>"); an action whose runs ran at different budgets
    (runs of different presets under one dir: a smoke run beside a quick one) is one method per
    budget, "<action>+<budget>" (label "PA-RL (4,000 physics steps)"), never pooled into one curve.

    Two runs of the same method and seed: ``duplicates="error"`` raises ReportError naming
    both; ``"longest"`` keeps the one that got furthest (most physics steps; ties -> the later
    path name) and warns.
    """
    if duplicates not in ("error", "longest"):
        raise ValueError(f"duplicates must be 'error' or 'longest', got {duplicates!r}")
    runs = list(runs)
    budgets: dict[str, set] = {}
    for r in runs:
        budgets.setdefault(r.action, set()).add(r.budget_label)
    by: dict[tuple[str, int], Run] = {}
    for r in runs:
        if len(budgets[r.action]) > 1:
            r = replace(r, action=f"{r.action}{VARIANT_SEP}{r.budget_label or 'budget not recorded'}")
        key = (r.action, r.seed)
        if key in by:
            other = by[key]
            if duplicates == "error":
                raise ReportError(f"two runs of {r.action} seed {r.seed}: {other.path} and {r.path} "
                                  f"(pass more specific dirs, or --duplicates longest)")
            keep, drop = sorted([other, r], key=lambda x: (x.last_step, str(x.path)), reverse=True)
            print(f"parl.report: warning: {r.action} seed {r.seed}: using {keep.path}, ignoring {drop.path}",
                  file=sys.stderr)
            by[key] = keep
        else:
            by[key] = r
    groups: dict[str, list[Run]] = {}
    for a in sorted({k[0] for k in by}, key=method_sort_key):
        groups[a] = sorted((v for k, v in by.items() if k[0] == a), key=lambda x: x.seed)
    return groups


def budget_warnings(groups: dict[str, list[Run]]) -> list[str]:
    """What a reader of a comparison must know about its budgets, one line each: a method whose
    seeds ran at different budgets (runs of different presets pooled into one curve), and methods
    that ran at different budgets (no comparison at one budget: experiment=equal_time gives every
    method the same physics steps). Empty when every run has one budget."""
    out = []
    per_method = {}
    for a, runs in groups.items():
        budgets = sorted({r.budget_label for r in runs if r.budget is not None})
        if len(budgets) > 1:
            out.append(f"{label(a)}: seeds at {len(budgets)} budgets pooled ({'; '.join(budgets)})")
        if len(budgets) == 1:
            per_method[a] = budgets[0]
    if len(set(per_method.values())) > 1:
        out.append("methods at different budgets (" + "; ".join(f"{label(a)} {b}" for a, b in per_method.items())
                   + "): not a comparison at one budget")
    return out


def as_variant(run: Run, variant: str) -> Run:
    """The run grouped as method "<action>+<variant>" (e.g. an ablation of the same interface)."""
    if VARIANT_SEP in variant or not variant:
        raise ReportError(f"variant name {variant!r}: must be non-empty and not contain {VARIANT_SEP!r}")
    return replace(run, action=f"{run.action}{VARIANT_SEP}{variant}")


def load(paths, duplicates: str = "error", variants: dict | None = None) -> dict[str, list[Run]]:
    """Find, read and group the runs below ``paths``: {action: [Run, ...]} (see group_runs).
    ``variants`` {dir: name}: runs below dir are grouped as "<action>+<name>" (dirs are searched too)."""
    variants = {Path(d).resolve(): n for d, n in (variants or {}).items()}
    runs = []
    for p in find_run_dirs(list(paths) + list(variants)):
        run = load_run(p)
        name = next((n for d, n in variants.items() if p == d or d in p.parents), None)
        runs.append(as_variant(run, name) if name else run)
    return group_runs(runs, duplicates=duplicates)
