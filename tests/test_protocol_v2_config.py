"""Protocol v2 in the config (issue 14, parts 2-3): each interface's own reference bounds
(conf/action/*.yaml `reference_bounds`), the `shared_reference` ablation preset, and the target
integration rule (`env.bounds.integration`), with clear errors for bad values."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra

from parl.config import ConfigError, env_kwargs, validate
from parl.envs.factory import make_env

ROOT = Path(__file__).resolve().parents[1]
OWN = {"apf": ["v_max", "l_max"], "tcp_vel": ["v_max"], "tcp_pose": [], "vices": []}


@pytest.fixture
def conf():
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        yield lambda *o: compose("config", overrides=list(o))
    GlobalHydra.instance().clear()


@pytest.mark.parametrize("action", sorted(OWN))
def test_defaults_follow_the_paper_and_shared_reference_routes_all(conf, action):
    cfg = conf(f"action={action}")
    validate(cfg)
    assert list(cfg.action.reference_bounds) == OWN[action]
    assert cfg.env.bounds.integration == "tick"
    env = make_env(**env_kwargs(cfg))
    assert list(env.base_env.reference.applies) == OWN[action]
    env.close()
    for preset in (["experiment=shared_reference"], ["experiment=[smoke,shared_reference]"]):
        cfg = conf(f"action={action}", *preset)
        validate(cfg)
        assert list(cfg.action.reference_bounds) == ["v_max", "l_max"]
        env = make_env(**env_kwargs(cfg))
        assert env.base_env.reference.applies == ("v_max", "l_max")
        env.close()
    assert conf(f"action={action}", "experiment=[smoke,shared_reference]").budget.amount == 4000


@pytest.mark.parametrize("override,match", [
    ("action.reference_bounds=[v_max,lead]", r"action.reference_bounds=.*allowed: a list of distinct names"),
    ("action.reference_bounds=[v_max,v_max]", r"action.reference_bounds"),
    ("env.bounds.integration=per_tick", r"env.bounds.integration='per_tick': allowed: tick, update"),
    ("env.bounds.v_max=-1", r"^env.bounds.v_max=-1.0: allowed range \(0, inf\) \(finite\)"),
    ("env.bounds.l_max=0", r"^env.bounds.l_max=0.0: allowed range \(0, inf\)"),
])
def test_bad_values_name_the_field(conf, override, match):
    cfg = conf("action=tcp_pose", override)
    with pytest.raises(ConfigError, match=match):
        validate(cfg)


def test_update_integration_composes(conf):
    cfg = conf("action=apf", "env.bounds.integration=update")
    validate(cfg)
    env = make_env(**env_kwargs(cfg))
    assert not env.base_env.tick_integration and env.base_env.reference.dt == pytest.approx(0.01)
    env.close()


def test_shared_reference_runs_from_the_command_line(tmp_path):
    """The preset composes with smoke and trains end to end (a TCP-Pose run through PA-RL's reference)."""
    cmd = [sys.executable, "-m", "parl.main", "action=tcp_pose", "experiment=[smoke,shared_reference]",
           "budget.amount=1000", "eval.every=1000", f"hydra.run.dir={tmp_path / 'run'}"]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert p.returncode == 0, p.stderr[-3000:]
    from omegaconf import OmegaConf

    run = tmp_path / "run"
    assert (run / "eval.csv").is_file(), sorted(x.name for x in run.iterdir())
    cfg = OmegaConf.load(run / "config.yaml")
    assert list(cfg.action.reference_bounds) == ["v_max", "l_max"] and cfg.env.bounds.integration == "tick"


def test_shared_reference_sweeps_every_interface_and_seed():
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose("config", overrides=["experiment=shared_reference"], return_hydra_config=True)
    GlobalHydra.instance().clear()
    assert dict(cfg.hydra.sweeper.params) == {"action": "apf,tcp_vel,tcp_pose,vices", "seed": "0,1,2"}
    # Its jobs get the per-job subdirs of every sweep (named from the overrides, experiment included).
    from omegaconf import OmegaConf
    assert "override_dirname" in OmegaConf.to_container(cfg.hydra.sweep, resolve=False)["subdir"]
