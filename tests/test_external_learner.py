"""A learner from outside parl (tests/external_learner: counting_sac.py and
conf/algo/counting_sac.yaml) trains and exports from the command line with no parl file touched,
found like an interface or a task (parl.plugins): its config reaches Hydra through
`hydra.searchpath`, `algo.cls` names its factory and `algo.name` the name it registers under.
A run dir's config is data: parl.export imports the factory it names only once allowed."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from omegaconf import OmegaConf
from outside_code import train_and_export

ROOT = Path(__file__).resolve().parents[1]
EXT = ROOT / "tests" / "external_learner"
NAME, CLS = "counting_sac", "counting_sac.make_counting_sac"


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """`python -m parl.main algo=counting_sac` smoke run, then parl.export of it, refused and allowed."""
    return train_and_export(EXT, tmp_path_factory.mktemp(NAME), [f"algo={NAME}", "action=tcp_vel"], allow=NAME)


def test_parl_itself_knows_nothing_of_it():
    assert not (ROOT / "conf" / "algo" / f"{NAME}.yaml").exists() and not list((ROOT / "parl").rglob(f"{NAME}*"))
    p = subprocess.run([sys.executable, "-c", "from parl.agents.learner import LEARNERS, learner_factory; "
                        "learner_factory({'name': 'sac'}); print(sorted(LEARNERS))"],
                       capture_output=True, text=True, cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert p.stdout.split() == ["['sac']"], p.stderr[-2000:]


def test_trains_with_the_learner_its_config_names(trained):
    run_dir, _, _ = trained
    cfg = OmegaConf.load(run_dir / "config.yaml")
    assert (cfg.algo.name, cfg.algo.cls, cfg.algo.lr) == (NAME, CLS, 3.0e-4)   # SAC's fields, tcp_vel's values
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["updates"] > 0 and summary["decisions"] >= 60, summary


def test_export_refuses_the_stored_factory_until_allowed(trained):
    run_dir, art, refused = trained
    err = refused.stderr.strip().splitlines()
    assert len(err) == 1 and f"algo.cls='{CLS}'" in err[0] and f"--allow-code {NAME}" in err[0], refused.stderr
    assert "Traceback" not in refused.stderr and not (run_dir.parent / "refused" / "policy.json").exists()
    spec = json.loads((art / "policy.json").read_text())
    assert spec["policy"]["output_dim"] == 3 and (art / "policy.pt2").is_file()


def test_its_own_field_reaches_the_run_and_its_factory(trained):
    run_dir, _, _ = trained
    cfg = OmegaConf.load(run_dir / "config.yaml")
    assert list(cfg.algo.counted) == ["update", "sync_policy", "deterministic_policy", "export_description"]
    assert not any("algo.counted" in f.read_text() or "counted:" in f.read_text()
                   for f in (ROOT / "parl").rglob("*.py"))   # no parl file declares it


def test_its_own_field_is_checked_by_its_own_class(monkeypatch):
    # the learner's dataclass (CountingSACConfig) checks the field it declares: its type, and its rule
    from parl.agents.learner import algo_config
    from parl.config_fields import ConfigError
    monkeypatch.syspath_prepend(str(EXT))
    monkeypatch.setenv("PARL_ALLOW_CODE", "counting_sac")
    with pytest.raises(ConfigError, match=r"^algo\.counted=7: expected List\[str\]"):
        algo_config({"name": NAME, "cls": CLS, "counted": 7})
    # through the command line: one line, exit 2, nothing written
    p = subprocess.run([sys.executable, "-m", "parl.main", f"algo={NAME}", "action=tcp_vel", "experiment=smoke",
                        "algo.counted=[nap]", f"hydra.searchpath=[file://{EXT / 'conf'}]"],
                       capture_output=True, text=True, cwd=ROOT, timeout=300,
                       env={**os.environ, "PYTHONPATH": f"{EXT}{os.pathsep}{ROOT}"})
    assert p.returncode == 2 and "algo.counted=['nap']: 'nap' is no seam method" in p.stderr, p.stderr[-2000:]
    assert "Traceback" not in p.stderr
