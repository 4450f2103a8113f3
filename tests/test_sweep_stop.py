"""A preempted sweep stops as a whole (issue #34, item 5): SIGTERM to the multirun process, under
Hydra's basic launcher and under joblib (hydra/launcher=local2), checkpoints the running job(s)
and starts no new one; rerunning the same command continues every job to its end."""
from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def rows(p: Path) -> list[dict]:
    with open(p, newline="") as f:
        return list(csv.DictReader(f))


def sweep_cmd(sweep: Path, seeds: str, *extra, entry=None):
    """The sweep's command line; entry: the command (default `python -m parl.main`)."""
    entry = entry or [sys.executable, "-m", "parl.main"]
    return [*entry, "-m", *extra, "action=tcp_vel", "experiment=smoke",
            "budget.amount=16000", "eval.every=4000", f"seed={seeds}", f"hydra.sweep.dir={sweep}"]


def job(sweep: Path, seed: int) -> Path:
    return sweep / f"action=tcp_vel,budget.amount=16000,eval.every=4000,experiment=smoke,seed={seed}"


def training(j: Path) -> bool:
    return (j / "train.csv").is_file() and len(rows(j / "train.csv")) >= 1 and not (j / "summary.json").exists()


@pytest.mark.long
@pytest.mark.parametrize("launcher,seeds,running,console", [("basic", "0,1", [0], False), ("local2", "0,1,2", [0, 1], False),
                                                            ("basic", "0,1", [0], True)])
def test_sigterm_to_a_sweep_checkpoints_the_running_jobs_and_starts_no_new_one(tmp_path, launcher, seeds, running, console):
    """console: through the parl-train console script as pip writes it (the same entry)."""
    extra = ["hydra/launcher=local2"] if launcher == "local2" else []
    sweep = tmp_path / "sweep"
    entry = None
    if console:
        from test_entry_points import _console_script
        entry = [str(_console_script(tmp_path, "parl-train"))]
    p = subprocess.Popen(sweep_cmd(sweep, seeds, *extra, entry=entry), cwd=ROOT, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    t0 = time.time()
    while not all(training(job(sweep, s)) for s in running):
        assert p.poll() is None, p.communicate()[1][-3000:]
        assert time.time() - t0 < 240
        time.sleep(0.05)
    p.send_signal(signal.SIGTERM)
    out, err = p.communicate(timeout=240)
    assert p.returncode == 128 + signal.SIGTERM and "Traceback" not in err, err[-3000:]   # a stopped sweep is no success
    assert "the sweep was stopped (SIGTERM): the running jobs checkpointed, no new job started" in err
    seeds_all = [int(s) for s in seeds.split(",")]
    for s in running:
        summary = json.loads((job(sweep, s) / "summary.json").read_text())
        assert summary["interrupted"] and summary["signal"] == "SIGTERM" and not summary["finished"]
        assert (job(sweep, s) / "checkpoint.pt").is_file()
    for s in set(seeds_all) - set(running):
        j = job(sweep, s)
        assert not (j / "checkpoint.pt").exists() and not (j / "train.csv").exists(), f"job seed={s} was started"
    # the rerun continues every job to its end, with no row lost or duplicated
    r = subprocess.run(sweep_cmd(sweep, seeds, *extra), cwd=ROOT, capture_output=True, text=True, timeout=400)
    assert r.returncode == 0, r.stderr[-3000:]
    assert r.stderr.count("continuing the same config") == len(running)
    for s in seeds_all:
        j = job(sweep, s)
        assert json.loads((j / "summary.json").read_text())["finished"], s
        train = rows(j / "train.csv")
        assert [int(x["episode"]) for x in train] == list(range(1, len(train) + 1))
