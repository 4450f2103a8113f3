"""Shared fixtures: one real multirun of smoke trainings, reused by the report and notebook tests."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def real_sweep(tmp_path_factory):
    """Two real tcp_vel smoke trainings (seeds 1, 2) in one Hydra multirun: a real sweep layout."""
    d = tmp_path_factory.mktemp("sweep")
    cmd = [sys.executable, "-m", "parl.main", "-m", "action=tcp_vel", "experiment=smoke", "seed=1,2",
           "budget_physics_steps=2000", "eval.every_physics_steps=1000", "eval.at_start=true",
           "env.task.timeout=1.0", "env.task.success_hold=0.2", f"hydra.sweep.dir={d}"]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=240, cwd=REPO)
    assert p.returncode == 0, p.stderr[-3000:]
    return d
