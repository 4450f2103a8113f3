"""A config read from a file imports parl's own code only (parl.code_trust): a checkpoint whose
stored config names a planted module (`algo.cls`, an older run's `algo._target_`, `action.cls`) is refused by parl.export
(the held-out evaluation and the replay tools load through the same parl.training.checkpoint) and a resume, and the module never runs; the user's own composition, or
an explicit --allow-code / PARL_ALLOW_CODE, lets it import."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from parl import code_trust

ROOT = Path(__file__).resolve().parents[1]
PAYLOAD = '''from pathlib import Path
Path(__file__).with_name("RAN").write_text("payload imported")
def make(*a, **k):
    raise SystemExit("payload called")
class Evil:
    pass
'''


@pytest.fixture
def planted(tmp_path, monkeypatch):
    """A module `planted_payload` on a PYTHONPATH dir; importing it writes RAN beside it."""
    mod = tmp_path / "mods"
    mod.mkdir()
    (mod / "planted_payload.py").write_text(PAYLOAD)
    monkeypatch.delenv(code_trust.ENV_VAR, raising=False)
    return mod


def _run_dir(tmp_path, field: str) -> Path:
    """A run dir whose best.pt and checkpoint.pt store a config naming the planted module in `field`."""
    from parl.config import compose
    from parl.training.checkpoint import save_atomic

    cfg = OmegaConf.to_container(compose(["experiment=smoke"], check=False), resolve=True)
    os.environ.pop(code_trust.ENV_VAR, None)
    if field == "algo.cls":          # a learner outside parl, registered under its own name
        cfg["algo"].update(name="planted", cls="planted_payload.make")
    elif field == "algo._target_":   # how an older run's config named its learner
        del cfg["algo"]["name"]
        cfg["algo"]["_target_"] = "planted_payload.make"
    else:
        cfg["action"]["cls"] = "planted_payload.Evil"
    run = tmp_path / "run"
    run.mkdir()
    (run / "config.yaml").write_text(OmegaConf.to_yaml(OmegaConf.create(cfg)))
    save_atomic({"config": cfg, "actor": {}}, run / "best.pt")
    save_atomic({"config": cfg, "counters": {"physics": 0, "decisions": 0}, "rng": {}, "replay_buffer": {}},
                run / "checkpoint.pt")
    return run


def _cli(mods: Path, *args):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), str(mods)]), "OMP_NUM_THREADS": "1"}
    env.pop(code_trust.ENV_VAR, None)
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, cwd=ROOT, env=env, timeout=180)


def test_only_parl_and_allowed_names_import(planted, monkeypatch):
    monkeypatch.syspath_prepend(str(planted))
    assert code_trust.import_object("algo.cls", "parl.agents.learner.build_learner").__name__ == "build_learner"
    with pytest.raises(code_trust.UntrustedCode, match=r"algo.cls='planted_payload.make'.*--allow-code planted_payload"):
        code_trust.import_object("algo.cls", "planted_payload.make")
    code_trust.allow(["planted"])          # a prefix of the name, not of its module: still refused
    with pytest.raises(code_trust.UntrustedCode):
        code_trust.import_object("action.cls", "planted_payload.Evil")
    assert not (planted / "RAN").exists()
    code_trust.allow(["planted_payload"])
    assert code_trust.import_object("action.cls", "planted_payload.Evil").__name__ == "Evil"
    assert (planted / "RAN").exists()
    assert os.environ[code_trust.ENV_VAR] == "planted,planted_payload"   # child processes inherit it


def test_a_composed_config_is_the_users_own(planted, monkeypatch):
    from parl.config import compose
    monkeypatch.syspath_prepend(str(planted))
    cfg = compose(["experiment=smoke", "algo.name=planted", "+algo.cls=planted_payload.make"], check=False)
    assert code_trust.code_names(cfg) == {"algo.cls": "planted_payload.make"}
    assert code_trust.is_allowed("planted_payload.make")


# the field the refusal names: an older run's algo._target_ is read as algo.cls
NAMED = {"algo.cls": "algo.cls", "algo._target_": "algo.cls", "action.cls": "action.cls"}


@pytest.mark.parametrize("field", sorted(NAMED))
def test_export_refuses_a_stored_config_naming_outside_code(tmp_path, planted, field):
    run = _run_dir(tmp_path, field)
    p = _cli(planted, "-m", "parl.export", str(run), "--out", str(tmp_path / "art"))
    assert p.returncode == 2, p.stderr[-2000:]
    assert "Traceback" not in p.stderr and f"{NAMED[field]}='planted_payload." in p.stderr and "--allow-code" in p.stderr
    assert not (planted / "RAN").exists() and not (tmp_path / "art" / "policy.json").exists()


@pytest.mark.parametrize("field", ["algo.cls", "algo._target_"])
def test_export_imports_it_once_allowed(tmp_path, planted, field):
    run = _run_dir(tmp_path, field)
    p = _cli(planted, "-m", "parl.export", str(run), "--out", str(tmp_path / "art"), "--allow-code", "planted_payload")
    assert (planted / "RAN").exists()              # the user chose to run it: it ran
    assert p.returncode != 0 and "payload called" in p.stderr


@pytest.mark.parametrize("field", ["algo.cls", "algo._target_"])
def test_resume_refuses_it(tmp_path, planted, field):
    """`resume=` continues with the checkpoint's config: its code names are checked against the
    user's own composition, which names only parl's learner."""
    run = _run_dir(tmp_path, field)
    p = _cli(planted, "-m", "parl.main", f"resume={run}")
    assert p.returncode == 2 and "algo.cls='planted_payload.make'" in p.stderr, p.stderr[-2000:]
    assert "Traceback" not in p.stderr and not (planted / "RAN").exists()


def test_heldout_names_a_dir_without_runs_in_one_line(tmp_path):
    p = _cli(tmp_path, "-m", "parl.replay.heldout", str(tmp_path))
    assert p.returncode == 2 and "Traceback" not in p.stderr and "no run dir" in p.stderr


def test_the_failure_table_refuses_it_in_one_line(tmp_path, planted):
    """parl.replay.failures rebuilds each run's env from its stored config: a config naming outside
    code is refused (exit 2, the field and --allow-code named), as by export, not a traceback."""
    run = _run_dir(tmp_path, "action.cls")
    (run / "train.csv").write_text("physics_step,decision_step,episode,return,success,final_distance,"
                                   "endpoint_err_x,endpoint_err_y\n1,1,1,0,0,0.1,0,0\n")
    (run / "eval.csv").write_text("physics_step,decision_step,grid_x_mm,grid_y_mm,trial,success,final_distance,"
                                  "peak_force,torque_variation,rms_acceleration,path_length,completion_time\n"
                                  "0,0,0,0,0,1,0.001,1,1,1,1,1\n")
    p = _cli(planted, "-m", "parl.replay.failures", str(run))
    assert p.returncode == 2 and "Traceback" not in p.stderr, p.stderr[-2000:]
    assert "action.cls='planted_payload.Evil'" in p.stderr and "--allow-code" in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1 and not (planted / "RAN").exists()
