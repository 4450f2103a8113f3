"""parl.deploy.sensor_frame: the training sensor's axes, a robot's, and the wrench re-expressed
between them (the FR3 cell's sensor sits a quarter turn about the tool axis off parl's Panda's)."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf

from parl.config import env_kwargs, upgrade_config
from parl.deploy.robot import RobotState
from parl.deploy.runtime import PolicyRuntime
from parl.deploy.safety import simulation_cell
from parl.deploy.sensor_frame import PARL_PANDA_SENSOR_AXES, WrenchFrame, sensor_axes
from parl.tasks.registry import make_task

ROOT = Path(__file__).resolve().parents[1]
RUNS = {"peg_in_hole": ROOT / "docs/results/confirmatory/runs/apf_s0",
        "surface_following": ROOT / "docs/results/tasks/surface_following/runs/apf_s0",
        "peg_in_hole_tight": ROOT / "docs/results/tasks/peg_in_hole_tight/runs/apf_s0"}


def rotation(rng) -> np.ndarray:
    q, r = np.linalg.qr(rng.standard_normal((3, 3)))
    q = q @ np.diag(np.sign(np.diag(r)))
    return q if np.linalg.det(q) > 0 else -q


@pytest.mark.parametrize("task", sorted(RUNS))
def test_the_default_axes_are_the_simulators_for_every_task(task):
    """Exports without observation.sensor_axes read as PARL_PANDA_SENSOR_AXES: the sensor's axes
    parl's scene has at each task's start posture (x along -y, y along -x, z down)."""
    kw = env_kwargs(upgrade_config(OmegaConf.load(RUNS[task] / "config.yaml")))
    sim = make_task(kw["task"]).make_sim(kw["gains"])
    np.testing.assert_allclose(sim.sensor_axes, PARL_PANDA_SENSOR_AXES, atol=1e-10)
    assert WrenchFrame(PARL_PANDA_SENSOR_AXES, sim.sensor_axes).identity   # parl's robot: the wrench untouched
    np.testing.assert_allclose(sim.sensor_axes, [[0, -1, 0], [-1, 0, 0], [0, 0, -1]], atol=2e-4)


@pytest.mark.parametrize("bad, why", [
    (np.eye(2), "allowed: a 3x3 rotation"),
    ([[1, 0, 0], [0, 1, 0], [0, 0, float("nan")]], "allowed: a 3x3 rotation"),
    ("ee", "allowed: a 3x3 rotation"),
    (np.diag([1.0, 1.0, 1.1]), "not a proper rotation"),
    (np.diag([1.0, -1.0, -1.0]) @ np.diag([1.0, 1.0, -1.0]), "not a proper rotation"),   # a mirror: det -1
])
def test_axes_that_are_no_rotation_are_refused_naming_the_field(bad, why):
    with pytest.raises(ValueError, match=f"^my.field.*{why}"):
        sensor_axes(bad, "my.field")


def test_the_wrench_reads_as_the_training_sensor_would_read_it():
    """A force and torque fixed in the task frame, read by a sensor with random axes: the map gives
    the training sensor's reading of the same wrench; the same axes pass it through untouched."""
    rng = np.random.default_rng(0)
    P = rotation(rng)
    for _ in range(50):
        R = rotation(rng)
        f, tau = rng.standard_normal(3), rng.standard_normal(3)
        robot_reads = np.r_[R.T @ f, R.T @ tau]
        np.testing.assert_allclose(WrenchFrame(P, R).apply(robot_reads), np.r_[P.T @ f, P.T @ tau], atol=1e-12)
    w = rng.standard_normal(6)
    for same in (WrenchFrame(P, P.copy()), WrenchFrame(P, None)):
        assert same.identity and same.apply(w) is w


def _runtime(art: Path, axes=None) -> PolicyRuntime:
    top = np.array(json.loads((art / "policy.json").read_text())["reference"]["sim_nominal_hole_top"])
    spec = json.loads((art / "policy.json").read_text())["reference"]["workspace"]
    return PolicyRuntime(art, top - [0.0, 0.0, 0.02], workspace_origin=top, sensor_axes=axes,
                         safety=simulation_cell(top + spec["low"], top + spec["high"]))


def test_a_robot_with_other_axes_gives_the_policy_the_training_wrench():
    """The committed PA-RL export (no sensor_axes: parl's Panda's): a state whose wrench a sensor
    mounted as franky's EE frame on the FR3 cell reports, with those axes declared, yields the
    observation and the decision of the same wrench read in the training axes; undeclared, the
    policy sees another observation."""
    art = RUNS["peg_in_hole"] / "export_selected"
    fr3 = np.diag([1.0, -1.0, -1.0])                          # the cell's sensor axes at the start pose
    top = np.array(json.loads((art / "policy.json").read_text())["reference"]["sim_nominal_hole_top"])
    f_task, tau_task = np.array([2.0, -1.0, -6.0]), np.array([0.05, 0.02, -0.01])
    P = PARL_PANDA_SENSOR_AXES
    trained = RobotState(0.0, top + [0.001, -0.002, 0.03], np.zeros(3), np.r_[P.T @ f_task, P.T @ tau_task])
    on_fr3 = RobotState(0.0, trained.tip_pos, np.zeros(3), np.r_[fr3.T @ f_task, fr3.T @ tau_task])
    ref, mapped, raw = _runtime(art), _runtime(art, fr3), _runtime(art)
    assert "states no observation.sensor_axes" in ref.notes[-1]
    a, b = ref.tick(trained), mapped.tick(on_fr3)
    raw.tick(on_fr3)
    np.testing.assert_allclose(mapped.last_observation, ref.last_observation, atol=1e-6)
    np.testing.assert_allclose(b[0], a[0], atol=1e-9)
    assert np.abs(raw.last_observation - ref.last_observation).max() > 0.05


def test_policy_json_sensor_axes_are_checked(tmp_path):
    from parl.deploy.weights import read_weights
    from parl.export import write_artifact

    art = tmp_path / "art"
    shutil.copytree(RUNS["peg_in_hole"] / "export_selected", art)
    spec = json.loads((art / "policy.json").read_text())
    tensors, _ = read_weights(art / "policy.safetensors")
    spec["observation"]["sensor_axes"] = np.diag([1.0, 1.0, -1.0]).tolist()        # a mirror
    write_artifact(art, spec, tensors, program=None)
    with pytest.raises(ValueError, match="policy.json observation.sensor_axes: not a proper rotation"):
        _runtime(art)
    spec["observation"]["sensor_axes"] = np.diag([1.0, -1.0, -1.0]).tolist()
    write_artifact(art, spec, tensors, program=None)
    rt = _runtime(art)
    np.testing.assert_array_equal(rt.sensor_axes, np.diag([1.0, -1.0, -1.0]))
    assert not any("sensor_axes" in n for n in rt.notes)
