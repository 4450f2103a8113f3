"""The tcp_vel observation's divisor is a field of its own (env.obs_scale.velocity), no longer the
reference's safety bound env.bounds.v_max: its default keeps the value (results do not move), a
config written before the field (no velocity) still divides by v_max, and changing the safety bound
no longer rescales what the policy sees."""
from __future__ import annotations

import numpy as np

from parl.config import compose, env_kwargs
from parl.config_fields import build_dataclass
from parl.envs.factory import make_env, observation_keys
from parl.tasks.base import ObsScale


def test_the_default_is_the_old_divisor():
    cfg = compose(["experiment=smoke"])
    assert cfg.env.obs_scale.velocity == cfg.env.bounds.v_max == 0.03
    assert env_kwargs(cfg)["obs_scale"].velocity_scale(0.05) == 0.03


def test_a_config_without_the_field_divides_by_v_max_as_it_did():
    old = build_dataclass("env.obs_scale", ObsScale, {"length": 0.05, "force": 10.0, "torque": 1.0})
    assert old.velocity is None and old.velocity_scale(0.05) == 0.05
    assert build_dataclass("env.obs_scale", ObsScale, {"velocity": 0.1}).velocity_scale(0.05) == 0.1


def tcp_vel_observation(overrides) -> np.ndarray:
    """The tcp_vel entries of the observation after a few commanded-velocity decisions."""
    env = make_env(**env_kwargs(compose(["experiment=smoke", "action=tcp_vel", *overrides])), seed=0)
    td = env.reset()
    for _ in range(5):
        td["action"] = env.action_spec.zero() + 0.3   # 9 mm/s per axis: inside both bounds
        td = env.step(td)["next"]
    assert "tcp_vel" in observation_keys(env).parts   # the policy sees it
    return td["tcp_vel"].numpy()


def test_the_safety_bound_no_longer_rescales_the_observation():
    # the same motion (its speed inside either bound); only env.bounds.v_max differs
    same = tcp_vel_observation([])
    wider = tcp_vel_observation(["env.bounds.v_max=0.06"])
    assert np.abs(same).max() > 0.1
    np.testing.assert_allclose(wider, same, atol=1e-6)
    legacy = tcp_vel_observation(["env.bounds.v_max=0.06", "env.obs_scale.velocity=null"])
    np.testing.assert_allclose(legacy, same / 2, atol=1e-6)


def test_an_artifact_exported_before_the_field_still_runs():
    # committed exports call the divisor observation.scales.v_max; the runtime reads either name
    import json
    from pathlib import Path

    from omegaconf import OmegaConf

    from parl.deploy.runtime import PolicyRuntime
    from parl.deploy.sim_robot import SimRobot
    run = Path(__file__).resolve().parents[1] / "docs/results/confirmatory/runs/apf_s0"
    art = run / "export_selected"
    scales = json.loads((art / "policy.json").read_text())["observation"]["scales"]
    assert "v_max" in scales and "velocity" not in scales
    kw = env_kwargs(OmegaConf.load(run / "config.yaml"))
    robot = SimRobot(kw["task"], kw["gains"], seed=3)
    robot.reset()
    rt = PolicyRuntime(art, robot.goal_hat, safety=robot.safety, workspace_origin=robot.nominal_hole_top)
    assert rt._v_scale == scales["v_max"] == 0.03
