"""`python -m parl.report.contact_rhythm RUN_DIR ... [--step N] [--contact F] [--band LOW,HIGH]`:
how a run's policy holds its contact in the evaluation episodes of one checkpoint, read from the
saved trajectories (trajectories/eval_<step>.npz: the F/T sensor's force, sampled every
eval.trajectory_every ticks).

Per run, over that evaluation's episodes: the share of samples in contact (|F| at or above the
contact threshold), the share of the contact time inside the force band and above it, how often
the contact breaks (a sample in contact followed by one out of it, in the same episode) per second
of contact, and the median |dF| between consecutive samples in contact. A held press breaks
rarely and changes little from sample to sample; a tapping one breaks several times a second.

The threshold defaults to 2 N, ten times the sensor's force noise (Table I: 0.2 N per axis): the
saved force is the noisy reading, whose magnitude alone exceeds 0.5 N in about one free-space
sample in ten, and each such flicker would count as a break. The band defaults to the run's
env.task.force_low..force_high where its task has one (else none unless --band). The checkpoint:
--step, else the held-out selected one (heldout.json), else the last evaluation with
trajectories. Exit status 2 on bad input.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np
import yaml

from parl.report.load import ReportError

DEFAULT_CONTACT = 2.0   # N: ten sensor-noise standard deviations (0.2 N per axis)


def rhythm(force: np.ndarray, episode: np.ndarray, t: np.ndarray, contact: float,
           band: tuple[float, float] | None = None) -> dict[str, float]:
    """The contact figures of one evaluation's samples (module docstring): force (n, 3) N, episode
    (n,) index, t (n,) s within its episode."""
    f = np.linalg.norm(np.asarray(force, dtype=float), axis=1)
    ep, t = np.asarray(episode), np.asarray(t, dtype=float)
    same = ep[1:] == ep[:-1]
    dt = float(np.median(np.diff(t)[same])) if same.any() else math.nan
    on = f >= contact
    held = on[:-1] & same                  # a sample in contact with a next one in its episode
    kept, n_on = held & on[1:], int(on.sum())
    out = {"episodes": int(np.unique(ep).size), "sample_s": dt, "in_contact": float(on.mean()) if f.size else math.nan,
           "breaks_per_s": float((held & ~on[1:]).sum() / (n_on * dt)) if n_on else math.nan,
           "median_dF": float(np.median(np.abs(np.diff(f))[kept])) if kept.any() else math.nan}
    if band is not None:
        low, high = band
        out["in_band"] = float(((f >= low) & (f <= high))[on].mean()) if n_on else math.nan
        out["over_band"] = float((f > high)[on].mean()) if n_on else math.nan
    return out


def checkpoint_step(run: Path, step: int | None) -> int:
    """--step, else the held-out selected checkpoint, else the last evaluation with trajectories."""
    if step is not None:
        return step
    held = run / "heldout.json"
    if held.is_file():
        try:
            return int(json.loads(held.read_text())["picks"]["selected"]["physics_step"])
        except (ValueError, KeyError, TypeError) as e:
            raise ReportError(f"{held}: no selected checkpoint ({e})") from None
    steps = sorted(int(p.stem.removeprefix("eval_")) for p in (run / "trajectories").glob("eval_*.npz")
                   if p.stem.removeprefix("eval_").isdigit())
    if not steps:
        raise ReportError(f"{run}: no trajectories/eval_*.npz (the evaluation's saved episodes)")
    return steps[-1]


def task_band(run: Path) -> tuple[float, float] | None:
    """env.task.force_low..force_high of the run's config, where its task has a band."""
    try:
        task = (yaml.safe_load((run / "config.yaml").read_text()) or {})["env"]["task"]
        return float(task["force_low"]), float(task["force_high"])
    except (OSError, yaml.YAMLError, KeyError, TypeError, ValueError):
        return None


def run_rhythm(run: Path, step: int | None, contact: float, band: tuple[float, float] | None) -> dict:
    step = checkpoint_step(run, step)
    path = run / "trajectories" / f"eval_{step:09d}.npz"
    if not path.is_file():
        raise ReportError(f"{path}: no trajectory file for checkpoint {step}")
    try:
        with np.load(path) as d:
            arrays = {k: d[k] for k in ("force", "episode", "t")}
    except (OSError, ValueError, KeyError) as e:
        raise ReportError(f"{path}: cannot read force, episode and t: {e}") from None
    band = band if band is not None else task_band(run)
    return {"run": run.name, "step": step, "band": band, **rhythm(arrays["force"], arrays["episode"], arrays["t"],
                                                                   contact, band)}


def _band(text: str) -> tuple[float, float]:
    try:
        low, high = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--band={text!r}: allowed: LOW,HIGH in N, 0 <= LOW < HIGH") from None
    if not 0 <= low < high:
        raise argparse.ArgumentTypeError(f"--band={text!r}: allowed: LOW,HIGH in N, 0 <= LOW < HIGH")
    return low, high


def _pct(v: float) -> str:
    return "n/a" if math.isnan(v) else f"{v:.1%}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m parl.report.contact_rhythm", description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", type=Path, nargs="+", help="run dirs with trajectories/")
    ap.add_argument("--step", type=int, help="the checkpoint's physics step (default: held-out selected, else last)")
    ap.add_argument("--contact", type=float, default=DEFAULT_CONTACT,
                    help=f"contact at |F| >= this, N (default {DEFAULT_CONTACT:g}: above the sensor noise)")
    ap.add_argument("--band", type=_band, help="the force band LOW,HIGH in N (default: the run's task's, if any)")
    a = ap.parse_args(argv)
    if not a.contact > 0:
        print(f"parl.report.contact_rhythm: --contact={a.contact}: allowed: > 0 N", file=sys.stderr)
        return 2
    rows = []
    for run in a.runs:
        try:
            rows.append(run_rhythm(run, a.step, a.contact, a.band))
        except ReportError as e:
            print(f"parl.report.contact_rhythm: {e}", file=sys.stderr)
            return 2
    print(f"contact at |F| >= {a.contact:g} N (the saved sensor reading)\n")
    print("| run | checkpoint | episodes | sample (ms) | in contact | in the band, of contact | over it | "
          "breaks per s of contact | median abs dF per sample (N) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        band = "" if r["band"] is None else f" ({r['band'][0]:g}-{r['band'][1]:g} N)"
        print(f"| {r['run']} | {r['step']:,} | {r['episodes']} | {1000 * r['sample_s']:.0f} | {_pct(r['in_contact'])} | "
              f"{_pct(r.get('in_band', math.nan))}{band} | {_pct(r.get('over_band', math.nan))} | "
              f"{r['breaks_per_s']:.2f} | {r['median_dF']:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
