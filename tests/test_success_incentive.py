"""scripts/success_incentive.py: the counterfactual check behind docs/design.md, "Success value"."""
from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "success_incentive.py"


def load_script():
    spec = importlib.util.spec_from_file_location("success_incentive", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_learner_return_under_both_readings():
    m = load_script()
    g, bonus = 0.9, 60.0
    r = np.array([1.0, 2.0, 3.0 + bonus])             # ends in a success
    terminal = 1.0 + g * 2.0 + g ** 2 * (3.0 + bonus)
    assert m.learner_return(r, True, 0, g, bonus, "terminal") == pytest.approx(terminal)
    assert m.learner_return(r, True, 0, g, bonus, "absorbing") == pytest.approx(terminal + g ** 3 * 3.0 / (1 - g))
    assert m.learner_return(r, True, 1, g, bonus, "terminal") == pytest.approx(2.0 + g * (3.0 + bonus))
    # a timeout is bootstrapped as the last reward held forever, whatever the reading
    r2 = np.array([1.0, 2.0])
    for mode in ("terminal", "absorbing"):
        assert m.learner_return(r2, False, 0, g, bonus, mode) == pytest.approx(1.0 + g * 2.0 + g ** 2 * 2.0 / (1 - g))


@pytest.mark.long
def test_runs_on_a_real_run_and_accounts_for_every_episode(real_sweep):
    run = next(p for p in sorted(real_sweep.iterdir()) if (p / "checkpoint.pt").is_file())
    p = subprocess.run([sys.executable, str(SCRIPT), str(run)], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert p.returncode == 0, p.stderr[-3000:]
    e = OmegaConf.load(run / "config.yaml").eval
    n = len(e.grid_mm) ** 2 * int(e.trials)
    rows = [ln for ln in p.stdout.splitlines() if ln.startswith("| ") and ln.split("|")[1].strip().isdigit()]
    assert [int(r.split("|")[1]) for r in rows] == list(range(n))
    for r in rows:   # each episode either succeeded or has both returns and both critic values
        cells = [c.strip() for c in r.split("|")[1:-1]]
        assert cells[2] in ("success", "fail") and (cells[2] == "success" or all(c != "-" for c in cells[3:]))
    assert f"/{n} policy successes" in p.stdout
    bad = subprocess.run([sys.executable, str(SCRIPT), str(run), "--switch", "1.5"], capture_output=True,
                         text=True, timeout=300, cwd=ROOT)
    assert bad.returncode == 2 and "--switch=1.5" in bad.stderr
