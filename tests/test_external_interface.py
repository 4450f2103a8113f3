"""An action interface from outside parl (tests/external_interface: tcp_accel.py and
conf/action/tcp_accel.yaml) trains, exports and deploys with no parl file touched.

The interface directory stands for a user's own project: its module is importable through
PYTHONPATH, its config reaches Hydra through `hydra.searchpath`, and `action.cls` in that config
names the class (parl.interfaces.base.interface_class). docs/adding_an_interface.md walks
through the same example.
"""
from __future__ import annotations

import dataclasses
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf
from outside_code import run_outside, train_and_export

ROOT = Path(__file__).resolve().parents[1]
EXT = ROOT / "tests" / "external_interface"
NAME, CLS = "tcp_accel", "tcp_accel.TCPAccelInterface"


def run(*args, timeout=300, rc=0):
    return run_outside(EXT, *args, timeout=timeout, rc=rc)


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """`python -m parl.main` smoke run of tcp_accel, then `python -m parl.export` of its best checkpoint."""
    return train_and_export(EXT, tmp_path_factory.mktemp(NAME), [f"action={NAME}"], allow="tcp_accel")


@pytest.fixture
def registered(monkeypatch):
    """tcp_accel importable and registered in this process (as action.cls does), removed afterwards."""
    from parl.interfaces import INTERFACES, interface_class

    monkeypatch.syspath_prepend(str(EXT))
    monkeypatch.setenv("PARL_ALLOW_CODE", CLS)   # the test's own trust (parl.code_trust)
    yield interface_class(NAME, CLS)
    INTERFACES.pop(NAME, None)


def test_parl_itself_knows_nothing_of_it():
    """The run below can only have used the files under tests/external_interface."""
    assert not (ROOT / "conf" / "action" / f"{NAME}.yaml").exists()
    assert not list((ROOT / "parl").rglob("tcp_accel*"))
    p = subprocess.run([sys.executable, "-c", "import parl.interfaces as i; print(sorted(i.INTERFACES))"],
                       capture_output=True, text=True, cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert NAME not in p.stdout and "apf" in p.stdout, p.stderr


def test_export_refuses_the_stored_class_until_allowed(trained):
    run_dir, _, refused = trained
    err = refused.stderr.strip().splitlines()
    assert len(err) == 1 and "action.cls='tcp_accel.TCPAccelInterface'" in err[0] and "--allow-code tcp_accel" in err[0]
    assert "Traceback" not in refused.stderr and not (run_dir.parent / "refused" / "policy.json").exists()


def test_trains_and_exports(trained):
    run_dir, art, _ = trained
    cfg = OmegaConf.load(run_dir / "config.yaml")
    assert cfg.action.name == NAME and cfg.action.cls == CLS
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["decisions"] >= 60, summary            # 1000 physics steps / 16 per decision
    rows = (run_dir / "eval.csv").read_text().splitlines()
    assert len(rows) >= 2 and rows[0].startswith("physics_step")
    spec = json.loads((art / "policy.json").read_text())
    it = spec["interface"]
    assert it["name"] == NAME and it["kwargs"]["cls"] == CLS and it["variable_impedance"] is False
    assert it["low"] == [-0.5] * 3 and it["high"] == [0.5] * 3
    assert spec["policy"]["input_dim"] == 15 and spec["policy"]["output_dim"] == 3
    assert [k["key"] for k in spec["observation"]["keys"]] == ["goal_rel", "wrench", "tcp_vel", "prev_action"]
    assert spec["reference"]["applies"] == ["v_max"]


def test_runtime_reproduces_training_env(trained, registered, tmp_path):
    """The exported artifact on the robot side (PolicyRuntime on SimRobot, imported class via
    policy.json's kwargs.cls) drives the peg along the training env's trajectory."""
    from test_deploy import check_bounds, env_rollout
    from test_deploy_trust import for_robot_period

    from parl.config import env_kwargs
    from parl.deploy.runtime import PolicyRuntime, run_robot_episode
    from parl.deploy.sim_robot import SimRobot

    run_dir, art, _ = trained
    art = for_robot_period(art, tmp_path / "art", 0.016)    # a 16 ms robot: the baselines' schedule
    cfg = OmegaConf.load(run_dir / "config.yaml")
    task = dataclasses.replace(env_kwargs(cfg)["task"], frozen_noise=True, timeout=10.0)
    offset = (0.012, -0.007)
    tr_env, obs_env, kw = env_rollout(run_dir, task, offset, 60)
    robot = SimRobot(task, kw["gains"], steps_per_command=16)
    robot.reset(hole_offset=offset)
    rt = PolicyRuntime(art, robot.goal_hat, safety=robot.safety, workspace_origin=robot.nominal_hole_top,
                       command_period=0.016)
    assert isinstance(rt.interface, registered) and rt.exact_timing
    log = run_robot_episode(robot, rt, len(tr_env["t"]) // 16)
    tr_rt = robot.trajectory()
    assert rt.decisions == 60 == len(obs_env)
    np.testing.assert_allclose(tr_rt["pos"], tr_env["pos"], atol=1e-5, rtol=0)
    np.testing.assert_allclose(tr_rt["x_d"], tr_env["x_d"], atol=1e-5, rtol=0)
    assert np.linalg.norm(np.diff(tr_env["pos"], axis=0), axis=1).sum() > 1e-3   # it moved
    check_bounds(log, rt.limits)
    _, _, K, D = rt.tick(robot.read_state())
    assert K is None and D is None                                            # gains are the robot's


@pytest.mark.long
def test_contract_tests_take_it_from_the_command_line():
    """The registry-iterating contract tests run on it with `--interface NAME=package.module.Class`."""
    p = run("-m", "pytest", "-q", "-p", "no:cacheprovider", "tests/test_interfaces.py", "tests/test_gym.py",
            "tests/test_evaluation.py", "tests/test_reference_bounds_env.py", "--interface", f"{NAME}={CLS}",
            "-k", NAME, timeout=600)
    summary = p.stdout.strip().splitlines()[-1]                  # e.g. "7 passed, 45 deselected in 12.4s"
    m = re.match(r"(\d+) passed, \d+ deselected\b", summary)
    assert m and int(m.group(1)) >= 7 and not re.search(r"failed|error", summary), p.stdout[-2000:]


def test_bad_class_path_names_the_field(monkeypatch):
    from parl.config import ConfigError, interface_kwargs

    monkeypatch.setenv("PARL_ALLOW_CODE", "no_such_module,os")   # trusted: the other checks follow
    for cls, match in [("no_such_module.X", "cannot import"), ("os.path", "not a subclass"),
                       ("parl.interfaces.tcp_vel.TCPVelInterface", "already")]:
        cfg = OmegaConf.create({"action": {"name": "x" if "tcp_vel" not in cls else "apf", "cls": cls}})
        with pytest.raises(ConfigError, match=rf"action\.cls=.*{match}"):
            interface_kwargs(cfg)


def test_its_own_fields_are_checked_from_its_config_class(registered):
    """The fields tcp_accel declares (TCPAccelConfig) are checked like parl's own: an unknown one,
    a wrong type and a value outside the declared range each name action.<field>."""
    from parl.config import ConfigError, interface_kwargs
    base = {"name": NAME, "cls": CLS, "max_accel": 0.5, "max_speed": 0.03, "decision_period": 0.016}
    assert interface_kwargs(OmegaConf.create({"action": base}))[0] == NAME
    for change, match in [({"max_jerk": 1.0}, r"action\.max_jerk: unknown field of action\.name=tcp_accel; allowed "
                                              r"fields: obs_exclude, reference_bounds, cls, max_accel, max_speed"),
                          ({"max_speed": "fast"}, r"action\.max_speed='fast': expected float"),
                          ({"max_speed": -0.03}, r"action\.max_speed=-0\.03: allowed range \(0, inf\)")]:
        with pytest.raises(ConfigError, match=match):
            interface_kwargs(OmegaConf.create({"action": {**base, **change}}))
