"""The per-episode metrics, defined once: name, unit, which way is better, definition, the
trajectory channels each reads and the function that computes it. Everything that names a metric
reads it from here: the evaluation (:func:`episode_metrics`, :func:`aggregate`), eval.csv's columns
(parl.csv_schema), the training log (``logged``), the report's summary, tables, figures and
statistics (``motion``, ``paper_rank``).

Adding a metric is one :func:`register` call, or, with no code of parl's touched and nothing to
import by hand, one entry of the run config's `eval.metrics` naming a Metric by its dotted path
(:func:`use`: the fourth plugin kind beside interfaces, learners and tasks, through the same trust
check): it is computed for every evaluation episode, written to eval.csv after the built-in
columns, averaged by :func:`aggregate` and listed in the report's motion tables (the report loads
the metrics a run's config.yaml names).

Trajectory channels (1 kHz, ``T`` samples; parl.evaluation.metrics): ``t`` (T,), ``pos``, ``vel``,
``force``, ``force_true`` (T, 3), ``tau`` (T, J), ``contact_force`` (T,) the net contact force on
the tool (N); ``goal`` (3,) the task's true goal; a task's
own channels (parl.tasks.base.Task.episode_record: per-tick arrays or one value per episode).
"""
from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from parl.code_trust import import_object
from parl.evaluation import metrics as M


@dataclass(frozen=True)
class Metric:
    name: str                    # eval.csv column and key of episode_metrics / aggregate
    label: str                   # table heading, without the unit
    unit: str                    # SI unit of the column
    better: str                  # "lower" | "higher"
    definition: str              # one line, for docs and --help
    channels: tuple[str, ...]    # trajectory arrays it reads
    compute: Callable[[Mapping[str, Any], float], float]   # (channels, dt) -> value
    motion: bool = True          # a motion-quality metric (the report's motion tables)
    logged: bool = False         # also sent to the scalar logger at every evaluation
    paper_rank: int | None = None   # position among the paper's four motion metrics (summary figures)
    family: str = "extra"        # eval.csv placement: core (first columns) | sensor (issue #13's) | extra
    when_present: bool = False   # computed only when its channels are in the trajectory (force_true)
    task: str | None = None      # the task whose runs have this column (a task's metric); None: every run

    def __post_init__(self):
        if self.better not in ("lower", "higher"):
            raise ValueError(f"metric {self.name!r}: better={self.better!r}, allowed: lower, higher")
        if self.family not in FAMILIES:
            raise ValueError(f"metric {self.name!r}: family={self.family!r}, allowed: {', '.join(FAMILIES)}")

    @property
    def heading(self) -> str:
        return f"{self.label} ({self.unit})"


FAMILIES = ("core", "sensor", "extra")

# Presentation order (the report's tables); eval.csv orders them by family.
_BUILTIN = (
    Metric("final_distance", "Final distance", "m", "lower", "||p_T - p_g||, tip to true goal at the end",
           ("pos", "goal"), lambda c, dt: M.final_distance(c["pos"], c["goal"]), motion=False, logged=True, family="core"),
    Metric("peak_force", "Peak force", "N", "lower", "max_t ||f_t|| of the measured (noisy) force",
           ("force",), lambda c, dt: M.peak_force(c["force"]), logged=True, paper_rank=0, family="core"),
    Metric("peak_force_true", "Peak force, noise-free", "N", "lower", "max_t ||f_t|| of the F/T force without the sensor's noise",
           ("force_true",), lambda c, dt: M.peak_force(M._as_traj(c["force_true"], "force_true")), motion=False,
           family="core", when_present=True),
    Metric("peak_force_filtered", "Peak force, 100 Hz sensor low-pass", "N", "lower",
           "peak of the measured force after a 2nd-order 100 Hz Butterworth low-pass",
           ("force",), lambda c, dt: M.peak_force_filtered(c["force"], dt), family="sensor"),
    Metric("torque_variation", "Torque variation", "N m", "lower", "mean_t ||tau_t - tau_{t-1}|| of the commanded torques",
           ("tau",), lambda c, dt: M.torque_variation(c["tau"]), logged=True, paper_rank=1, family="core"),
    Metric("rms_acceleration", "RMS acceleration", "m/s²", "lower", "RMS of the tip acceleration at 1 kHz",
           ("vel",), lambda c, dt: M.rms_acceleration(c["vel"], dt), logged=True, paper_rank=3, family="core"),
    Metric("rms_acceleration_100hz", "RMS acceleration, 100 Hz samples", "m/s²", "lower",
           "RMS of the tip acceleration from the velocity sampled every 10 ms",
           ("vel",), lambda c, dt: M._coarse_or_nan(c["vel"], dt), family="sensor"),
    Metric("path_length", "Path length", "m", "lower", "sum_t ||p_t - p_{t-1}||",
           ("pos",), lambda c, dt: M.path_length(c["pos"]), logged=True, paper_rank=2, family="core"),
)
_CSV_ORDER_BUILTIN = ("final_distance", "peak_force", "peak_force_true", "torque_variation", "rms_acceleration",
                      "path_length", "peak_force_filtered", "rms_acceleration_100hz")
METRICS: list[Metric] = list(_BUILTIN)
# Columns of an episode row that are not trajectory metrics: success (0/1) and its time.
OUTCOME_COLUMNS = ("success", "completion_time")


def register(metric: Metric) -> Metric:
    """Add a metric (family "extra": its column comes after the built-in ones). A name already
    registered is refused."""
    if any(m.name == metric.name for m in METRICS) or metric.name in OUTCOME_COLUMNS:
        raise ValueError(f"a metric named {metric.name!r} is already registered")
    METRICS.append(metric)
    return metric


def use(entries, field: str = "eval.metrics") -> list[str]:
    """The metric plugins a config names (eval.metrics), ready: a registered name (parl's own, a
    task's) is looked up; a dotted path ("package.module.NAME" of a Metric outside parl) is imported
    through parl.code_trust (a config read from a file imports outside code only once allowed) and
    registered, once. ValueError naming the entry otherwise. Returns their names."""
    out = []
    for i, entry in enumerate(entries or ()):
        where, entry = f"{field}[{i}]", str(entry)
        if "." not in entry:
            if entry not in names():
                raise ValueError(f"{where}={entry!r}: unknown metric; allowed: {', '.join(names())}, or a dotted "
                                 "path package.module.NAME of a parl.evaluation.registry.Metric")
            out.append(entry)
            continue
        metric = import_object(where, entry)
        if not isinstance(metric, Metric):
            raise ValueError(f"{where}={entry!r}: {metric!r} is not a parl.evaluation.registry.Metric")
        have = next((m for m in METRICS if m.name == metric.name), None)
        if have is None:
            register(metric)
        elif have is not metric:
            raise ValueError(f"{where}={entry!r}: a metric named {metric.name!r} is already registered")
        out.append(metric.name)
    return out


def unregister(name: str) -> None:
    """Remove a metric registered with :func:`register` (built-in ones stay)."""
    if name in _CSV_ORDER_BUILTIN:
        raise ValueError(f"{name!r} is a built-in metric")
    METRICS[:] = [m for m in METRICS if m.name != name]


def names() -> list[str]:
    return [m.name for m in METRICS]


def columns(family: str, task: str | None = None) -> list[str]:
    """eval.csv columns of one family in a run of `task`, in their fixed order (built-in first, then
    registration order): a task's metrics are columns of its own runs only, whatever else the
    process has imported."""
    fam = [m.name for m in METRICS if m.family == family and m.task in (None, task)]
    return sorted(fam, key=lambda n: _CSV_ORDER_BUILTIN.index(n) if n in _CSV_ORDER_BUILTIN else len(_CSV_ORDER_BUILTIN))


def motion_metrics() -> list[Metric]:
    return [m for m in METRICS if m.motion]


def paper_metrics() -> list[Metric]:
    """The paper's four motion metrics, in its order."""
    return sorted((m for m in METRICS if m.paper_rank is not None), key=lambda m: m.paper_rank)


def logged() -> list[str]:
    return [m.name for m in METRICS if m.logged]


# -- one episode, one evaluation ----------------------------------------------------------------
def episode_metrics(traj: Any, goal: Any, success: bool, dt: float = M.CONTROL_DT,
                    success_time: float | None = None) -> dict[str, float | bool]:
    """Every registered metric of one episode, plus success and completion_time.

    traj: mapping or object with the channels the metrics read (module doc; ``force_true`` is
    optional). goal: (3,) the task's true goal, m. success: whether the episode succeeded.
    dt: sampling interval, s; ``t`` must advance by exactly ``dt`` per sample, since the metrics
    are only comparable at one fixed rate. success_time: time of success, s; None with success
    true: the last sample time (the episode ends as soon as success holds, reading R5). Ignored
    for failed episodes, whose completion_time is NaN.
    """
    dt = M._check_dt(dt)
    t = np.asarray(M._get(traj, "t"), dtype=float)
    if t.ndim != 1 or t.shape[0] < 1 or not np.all(np.isfinite(t)):
        raise ValueError(f"t must be a finite (T,) array with T >= 1, got shape {t.shape}")
    T = t.shape[0]
    if T > 1 and not np.allclose(np.diff(t), dt, rtol=1e-6, atol=1e-9):
        raise ValueError(f"t is not sampled at the fixed interval dt={dt} s")
    needed = {ch for m in METRICS for ch in m.channels if ch not in ("goal", "t")}
    optional = {ch for m in METRICS if m.when_present for ch in m.channels}
    chans: dict[str, Any] = {"t": t, "goal": goal}
    for k in sorted(needed):
        a = M._get(traj, k, required=k not in optional)
        if a is None:
            continue
        n = np.shape(a)[0] if np.ndim(a) >= 1 else None
        if n is not None and n != T:     # a per-tick channel, or one value of the episode (a task's record)
            raise ValueError(f"{k} has {n} samples but t has {T}")
        chans[k] = a
    success = bool(success)
    out: dict[str, float | bool] = {"success": success}
    for m in METRICS:
        if m.when_present and not all(ch in chans for ch in m.channels):
            continue
        out[m.name] = float(m.compute(chans, dt))
    out["completion_time"] = (M.completion_time(t, t[-1] if success_time is None else success_time)
                              if success else float("nan"))
    return out


def aggregate(rows: Iterable[Mapping[str, Any]]) -> dict[str, float | int]:
    """One evaluation's episode rows -> n_episodes, success_rate (in [0, 1]), the mean of every
    registered metric over ALL episodes, failed ones included (the paper averages motion quality
    over all 27 episodes), and completion_time, the mean over successful episodes only (NaN if
    none succeeded)."""
    rows = list(rows)
    if not rows:
        raise ValueError("rows must contain at least one episode")
    for i, r in enumerate(rows):
        if "success" not in r:
            raise ValueError(f"rows[{i}] is missing 'success'")
    success = np.array([bool(r["success"]) for r in rows])
    out: dict[str, float | int] = {"n_episodes": len(rows), "success_rate": float(success.mean())}
    for k in names():
        have = [k in r for r in rows]
        if not any(have):
            continue
        if not all(have):
            # averaging over a subset would silently change the denominator
            raise ValueError(f"rows: {k!r} is present in some episodes but not all")
        out[k] = float(np.mean([float(r[k]) for r in rows]))
    ct = [float(r["completion_time"]) for r, s in zip(rows, success) if s and "completion_time" in r]
    ct = [c for c in ct if np.isfinite(c)]
    out["completion_time"] = float(np.mean(ct)) if ct else float("nan")
    return out
