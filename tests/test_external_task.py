"""A task from outside parl (tests/external_task: surface_press.py and conf/task/surface_press.yaml)
trains, evaluates, reports and exports with no parl file touched, and every action interface runs
on it under the env contract.

The task directory stands for a user's own project: its module is importable through PYTHONPATH,
its config reaches Hydra through `hydra.searchpath` (`task=surface_press` fills env.task), and
`env.task.cls` names the class (parl.tasks.registry.task_class). docs/adding_a_task.md walks through
the same example.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf
from outside_code import run_outside

ROOT = Path(__file__).resolve().parents[1]
EXT = ROOT / "tests" / "external_task"
NAME, CLS = "surface_press", "surface_press.SurfacePressTask"


def run(*args, timeout=300):
    return run_outside(EXT, *args, timeout=timeout)


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """`python -m parl.main task=surface_press` smoke run, then export and report of it."""
    d = tmp_path_factory.mktemp(NAME)
    run("-m", "parl.main", f"task={NAME}", "action=tcp_vel", "experiment=smoke",
        f"hydra.searchpath=[file://{EXT / 'conf'}]", "budget.amount=2000", "eval.every=2000", "logger=csv",
        f"hydra.run.dir={d / 'run'}")
    # the run dir's config is data: the task class it names is imported once allowed (parl.code_trust)
    run("-m", "parl.export", str(d / "run"), "--out", str(d / "artifact"), "--allow-code", "surface_press")
    run("-m", "parl.report", str(d / "run"), "--out", str(d / "report"), "--no-statistics")
    return d


@pytest.fixture(scope="module")
def task_module():
    sys.path.insert(0, str(EXT))
    try:
        import surface_press
        yield surface_press
    finally:
        sys.path.remove(str(EXT))


def test_parl_itself_knows_nothing_of_it():
    """The run below can only have used the files under tests/external_task."""
    assert not (ROOT / "conf" / "task" / f"{NAME}.yaml").exists()
    assert not list((ROOT / "parl").rglob(f"{NAME}*"))
    p = subprocess.run([sys.executable, "-c", "from parl.tasks.base import TASKS; from parl.tasks.registry import task_class; task_class(None); "
                        "print(sorted(TASKS))"], capture_output=True, text=True, cwd=ROOT,
                       env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert NAME not in p.stdout and "peg_in_hole" in p.stdout, p.stderr


def test_trains_evaluates_reports_and_exports(trained):
    cfg = OmegaConf.load(trained / "run" / "config.yaml")
    assert cfg.env.task.name == NAME and cfg.env.task.cls == CLS and cfg.env.task.force_high == 8.0
    summary = json.loads((trained / "run" / "summary.json").read_text())
    assert summary["decisions"] >= 125, summary           # 2000 physics steps / 16 per decision
    rows = (trained / "run" / "eval.csv").read_text().splitlines()
    assert len(rows) >= 2 and rows[0].startswith("physics_step")
    assert rows[0].split(",")[-1] == "press_band_error"   # the column the task adds to the logs
    train = (trained / "run" / "train.csv").read_text().splitlines()
    assert len(train) >= 2                                # the 2 s smoke episode ended at least once
    spec = json.loads((trained / "artifact" / "policy.json").read_text())
    assert spec["task"]["name"] == NAME and spec["task"]["cls"] == CLS and spec["task"]["force_low"] == 2.0
    assert "goal_depth" not in spec["reference"]         # peg-in-hole's entries are peg-in-hole's
    assert (trained / "report" / "results.md").is_file()


DEPLOY = r"""
import sys
import numpy as np
from parl.deploy.runtime import PolicyRuntime, run_robot_episode
from parl.deploy.sim_robot import SimRobot
from surface_press import SurfacePressTask
robot = SimRobot(SurfacePressTask(), seed=0)
robot.reset()
try:
    rt = PolicyRuntime(sys.argv[1], robot.goal_hat, safety=robot.safety, workspace_origin=robot.frame_origin)
except ValueError as e:
    print("refused:", e)
    raise SystemExit(0)
log = run_robot_episode(robot, rt, 50, done=lambda: robot.done)
print("ran:", rt.task_name, type(rt.observer).__name__, len(log["time"]), bool(np.isfinite(log["x_d"]).all()))
"""


def test_its_policy_deploys_only_with_its_module_allowed(trained):
    """The robot runtime builds the task's observation from the task policy.json names: the class
    (task.cls) is imported only where the user allows its module, then the policy runs the
    simulated cell of the task."""
    art = str(trained / "artifact")
    refused = run("-c", DEPLOY, art).stdout
    assert "refused: policy.json task.cls='surface_press.SurfacePressTask' names code outside parl" in refused
    ran = run("-c", "import os; os.environ['PARL_ALLOW_CODE'] = 'surface_press'\n" + DEPLOY, art).stdout
    assert "ran: surface_press PegInHoleObserver 50 True" in ran, ran


def test_bad_task_class_names_the_field(monkeypatch):
    from parl.config import ConfigError, task_config

    monkeypatch.delenv("PARL_ALLOW_CODE", raising=False)
    with pytest.raises(ConfigError, match=r"env\.task\.cls='surface_press.SurfacePressTask' names code outside parl"):
        task_config(OmegaConf.create({"env": {"task": {"name": "x", "cls": CLS}}}))   # not composed here
    monkeypatch.setenv("PARL_ALLOW_CODE", "no_such_module,os")   # trusted: the other checks follow
    for cls, match in [("no_such_module.X", "cannot import"), ("os.path", "not a subclass")]:
        cfg = OmegaConf.create({"env": {"task": {"name": "x", "cls": cls}}})
        with pytest.raises(ConfigError, match=rf"env\.task\.cls=.*{match}"):
            task_config(cfg)
    with pytest.raises(ConfigError, match=r"env\.task\.name='nope'.*allowed: peg_in_hole"):
        task_config(OmegaConf.create({"env": {"task": {"name": "nope"}}}))


def test_a_task_declaring_a_bad_reward_at_rest_is_refused_at_its_import(tmp_path, monkeypatch):
    """Task.reward_at_rest is checked as the class is defined: a task module declaring a value
    the learner cannot read fails when the config names it, the field and the allowed values in
    one line, not at the first training batch."""
    from parl.code_trust import PluginDeclarationError
    from parl.config import ConfigError, task_config
    from parl.tasks.base import Task

    with pytest.raises(PluginDeclarationError, match=r"Resting\.reward_at_rest='forever': allowed: dense, none"):
        type("Resting", (Task,), {"reward_at_rest": "forever"})
    (tmp_path / "resting_task.py").write_text(
        "from parl.tasks.base import Task\n\n\nclass RestingTask(Task):\n    reward_at_rest = 'forever'\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv("PARL_ALLOW_CODE", "resting_task")
    cfg = OmegaConf.create({"env": {"task": {"name": "resting", "cls": "resting_task.RestingTask"}}})
    with pytest.raises(ConfigError, match=r"env\.task\.cls='resting_task\.RestingTask': RestingTask\.reward_at_rest="
                                          r"'forever': allowed: dense, none"):
        task_config(cfg)


@pytest.mark.parametrize("action", ["apf", "tcp_vel", "tcp_pose", "vices"])
def test_every_interface_runs_on_it(task_module, action):
    """The env contract on the external task: specs, bounded finite observations, seeding."""
    from torchrl.envs.utils import check_env_specs

    from parl.envs.factory import make_env

    task = task_module.SurfacePressTask(task_module.SurfacePressConfig(timeout=2.0, success_hold=0.5))
    env = make_env(action, task=task, seed=0)
    check_env_specs(env)

    def rollout(seed):
        env.set_seed(seed)
        torch.manual_seed(seed)
        return env.rollout(6, break_when_any_done=False)

    a, b = rollout(3), rollout(3)
    obs = a["next", "observation"]
    assert torch.isfinite(obs).all() and (a["action"].abs() <= 1).all()
    assert torch.equal(obs, b["next", "observation"])
    assert np.linalg.norm(env.base_env.sim.tip_pos - env.base_env.sim.start_tip) > 0   # it moved
