"""Throughput of a 2-job joblib multirun against one job alone (the same training config).

Both sides are whole `python -m parl.main` invocations, start-up included, run one after the
other: speedup = 2 * t(one job) / t(two parallel jobs). On 2 cores the ideal is 2.0.
"""
from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _overrides(quick: bool) -> list[str]:
    budget = 3000 if quick else 12000
    return ["action=tcp_vel", "experiment=smoke", f"budget.amount={budget}",
            f"eval.every={budget}", "torch_threads=1"]


def _timed(cmd: list[str]) -> float:
    t = time.perf_counter()
    p = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=1200)
    if p.returncode != 0:
        raise RuntimeError(f"bench multirun: {' '.join(cmd)} failed:\n{p.stderr[-2000:]}")
    return time.perf_counter() - t


def run(quick: bool) -> tuple[dict, dict]:
    ov = _overrides(quick)
    with tempfile.TemporaryDirectory() as d:
        one = _timed([sys.executable, "-m", "parl.main", *ov, "seed=0", f"hydra.run.dir={d}/one"])
        two = _timed([sys.executable, "-m", "parl.main", "-m", "hydra/launcher=local2", *ov, "seed=0,1",
                      f"hydra.sweep.dir={d}/two"])
    figs = {"multirun.one_job_wall_s": one, "multirun.two_jobs_wall_s": two,
            "multirun.two_job_speedup": 2.0 * one / two}
    return figs, {"overrides": ov}
