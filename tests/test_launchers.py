"""Hydra launchers: a real 2-job multirun of `python -m parl.main` through submitit_local (joblib's,
conf/hydra/launcher/local2.yaml, runs in tests/test_sweeps.py), and the joblib and Slurm launcher
configs composing.

"""
from __future__ import annotations

import csv
import json
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
LAUNCHERS = {
    # submitit's default folder `.submitit/%j` races: the job controller opens its log in the
    # per-job folder the parent creates after the fork (CI lost that race once under load).
    # A folder without %j is created by the controller itself (docs/launchers.md).
    "submitit_local": ["hydra/launcher=submitit_local", "hydra.launcher.timeout_min=5",
                       "hydra.launcher.cpus_per_task=1",
                       "hydra.launcher.submitit_folder=${hydra.sweep.dir}/.submitit"],
}
# joblib (hydra/launcher=local2) runs for real in tests/test_sweeps.py (a 2-job sweep, SIGKILLed and
# rerun against an uninterrupted one); this file checks its config only.
TARGETS = {"submitit_local": "hydra_submitit_launcher.submitit_launcher.LocalLauncher"}


@pytest.fixture(scope="module")
def sweeps(tmp_path_factory):
    base = tmp_path_factory.mktemp("sweeps")
    out = {}
    for name, extra in LAUNCHERS.items():   # one after the other: each already runs 2 jobs on the 2 cores
        sweep = base / name
        cmd = [sys.executable, "-m", "parl.main", "-m", *extra, "experiment=smoke", "seed=0,1",
               f"hydra.sweep.dir={sweep}"]
        t0 = time.perf_counter()
        r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)
        out[name] = (sweep, r.returncode, r.stdout + r.stderr, time.perf_counter() - t0)
    return out


def _rows(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.long
@pytest.mark.parametrize("launcher", list(LAUNCHERS))
def test_two_job_multirun(sweeps, launcher):
    sweep, rc, log, wall = sweeps[launcher]
    assert rc == 0, log[-4000:]
    multirun = yaml.safe_load((sweep / "multirun.yaml").read_text())
    assert multirun["hydra"]["launcher"]["_target_"].endswith(TARGETS[launcher])
    jobs = sorted(p for p in sweep.iterdir() if p.is_dir() and not p.name.startswith("."))
    assert [j.name for j in jobs] == ["experiment=smoke,seed=0", "experiment=smoke,seed=1"]
    budgets = []
    for seed, job in enumerate(jobs):
        summary = json.loads((job / "summary.json").read_text())
        assert summary["seed"] == seed and summary["action"] == "apf" and not summary["interrupted"]
        cfg = yaml.safe_load((job / "config.yaml").read_text())
        assert cfg["seed"] == seed
        assert cfg["budget"]["unit"] == "physics_steps" and summary["finished"]
        assert summary["physics_steps"] >= cfg["budget"]["amount"]
        budgets.append(summary["physics_steps"])
        train = _rows(job / "train.csv")
        assert len(train) == summary["episodes"] >= 1
        ev = _rows(job / "eval.csv")
        assert len(ev) >= 1 and all(r["success"] in ("0", "1") for r in ev)
        assert (job / "best.pt").is_file() and (job / "checkpoint.pt").is_file()
    # Different seeds, different runs.
    a, b = (_rows(j / "train.csv") for j in jobs)
    assert [r["return"] for r in a] != [r["return"] for r in b]


def test_slurm_launcher_config_composes():
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose("config", overrides=["hydra/launcher=slurm", "hydra.launcher.partition=cpu"],
                      return_hydra_config=True)
    la = cfg.hydra.launcher
    assert la._target_ == "hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher"
    assert (la.partition, la.timeout_min, la.cpus_per_task, la.gpus_per_node, la.mem_gb, la.array_parallelism) \
        == ("cpu", 1440, 1, 0, 4, 32)
    assert list(la.setup) == ["export OMP_NUM_THREADS=1"]
    # The submitit structured schema rejects fields it does not know: the file only uses real ones.
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        with pytest.raises(Exception, match="no_such_field"):
            compose("config", overrides=["hydra/launcher=slurm", "hydra.launcher.no_such_field=1"],
                    return_hydra_config=True)


def test_joblib_launcher_config_composes():
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose("config", overrides=["hydra/launcher=local2"], return_hydra_config=True)
    la = cfg.hydra.launcher
    assert la._target_ == "hydra_plugins.hydra_joblib_launcher.joblib_launcher.JoblibLauncher" and la.n_jobs == 2
