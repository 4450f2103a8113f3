"""parl.export: the torch.export artifact reproduces the training actor's deterministic action,
loads with torch alone (TorchRL, TensorDict and Hydra blocked), and policy.json describes the
observation, action, timing and bounds the runtime needs.

The runs are real (in-process) smoke trainings: Hydra composition of conf/ with experiment=smoke,
validated, then parl.training.loop.train, which writes best.pt and checkpoint.pt.
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf
from tensordict import TensorDict
from torchrl.envs.utils import ExplorationType, set_exploration_type

from parl.agents.sac import make_actor_critic, make_sac
from parl.config import env_kwargs, validate
from parl.envs.factory import make_env
from parl.deploy.runtime import embedded_spec, load_policy
from parl.export import export, main as export_main

from conftest import smoke_run  # noqa: E402  (shared with test_export/test_deploy)

ROOT = Path(__file__).resolve().parents[1]
# Baselines decide every 16 ms: a shorter budget keeps their smoke run at ~60 decisions.
OVERRIDES = {"apf": [], "tcp_vel": ["budget.amount=1000", "eval.every=1000"]}
LIM32 = float(np.float32(1.0 - 1e-6))



@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    base = tmp_path_factory.getbasetemp() / "smoke_runs"
    return {a: smoke_run(a, base, OVERRIDES[a]) for a in ("apf", "tcp_vel")}


@pytest.fixture(scope="module")
def artifacts(runs, tmp_path_factory):
    return {(a, c): export(runs[a], c, tmp_path_factory.mktemp(f"{a}_{c}")) for a in runs for c in ("best", "last")}


def training_actor(run: Path, checkpoint: str):
    """The actor as training builds it, loaded the way the loop saves/resumes (independent of parl.export)."""
    cfg = OmegaConf.load(run / "config.yaml")
    env = make_env(**env_kwargs(cfg))
    actor, qvalue = make_actor_critic(env, list(cfg.algo.hidden_sizes),
                                      critic_layer_norm=bool(cfg.algo.get("critic_layer_norm", False)))
    if checkpoint == "best":
        actor.load_state_dict(torch.load(run / "best.pt", weights_only=True)["actor"])
    else:
        a = cfg.algo
        loss, _, _ = make_sac(actor, qvalue, a.gamma, a.tau, a.lr, a.alpha_init)
        loss.load_state_dict(torch.load(run / "checkpoint.pt", weights_only=True)["loss"])
    return cfg, env, actor


@pytest.mark.parametrize("checkpoint", ["best", "last"])
@pytest.mark.parametrize("action", ["apf", "tcp_vel"])
def test_exported_policy_equals_training_actor(runs, artifacts, action, checkpoint):
    out = artifacts[action, checkpoint]
    policy = load_policy(out)
    cfg, env, actor = training_actor(runs[action], checkpoint)
    D = env.observation_spec["observation"].shape[-1]
    gen = torch.Generator().manual_seed(7)
    # O(1) observations plus large ones that saturate the tanh (exercises TorchRL's safe-tanh clamp).
    obs = torch.cat([torch.randn(400, D, generator=gen), 200.0 * torch.randn(100, D, generator=gen)])
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        ref = actor(TensorDict({"observation": obs}, batch_size=[obs.shape[0]]))["action"]
        got = policy(obs)
        single = policy(obs[:1])   # the runtime's batch of one
    torch.testing.assert_close(got, ref, atol=1e-6, rtol=0.0)
    torch.testing.assert_close(single, ref[:1], atol=1e-6, rtol=0.0)
    assert got.shape == (obs.shape[0], env.action_spec.shape[-1]) and got.dtype == torch.float32
    assert float(ref.abs().max()) == LIM32          # the clamp at 1 - 1e-6 was hit and reproduced
    # Not vacuous: a freshly initialised actor acts differently.
    fresh, _ = make_actor_critic(env, list(cfg.algo.hidden_sizes))
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        other = fresh(TensorDict({"observation": obs[:50]}, batch_size=[50]))["action"]
    assert float((other - ref[:50]).abs().max()) > 1e-3


@pytest.mark.parametrize("action", ["apf", "tcp_vel"])
def test_policy_json_describes_runtime_inputs(runs, artifacts, action):
    out = artifacts[action, "best"]
    spec = json.loads((out / "policy.json").read_text())
    cfg = OmegaConf.load(runs[action] / "config.yaml")
    env = make_env(**env_kwargs(cfg))
    base = env.base_env
    iface = base.interface
    # Embedded copy in the torch.export archive is the file, byte for byte (and torch reads it too).
    assert embedded_spec(out / "policy.pt2") == (out / "policy.json").read_bytes()
    extra = {"policy.json": ""}
    torch.export.load(str(out / "policy.pt2"), extra_files=extra)   # our own file: trusted here
    assert json.loads(extra["policy.json"]) == spec
    assert spec["format"] == "parl-policy/3" and spec["policy"]["file"] == "policy.safetensors"
    assert [L["type"] for L in spec["policy"]["network"]["layers"]] == ["linear", cfg.algo.activation] * len(
        cfg.algo.hidden_sizes) + ["linear"]
    assert spec["policy"]["hidden_sizes"] == list(cfg.algo.hidden_sizes)
    assert spec["policy"]["activation"] == cfg.algo.activation
    assert spec["interface"]["name"] == action
    assert spec["interface"]["kwargs"] == {k: v for k, v in OmegaConf.to_container(cfg.action).items() if k != "name"}
    np.testing.assert_array_equal(spec["interface"]["low"], iface.low)
    np.testing.assert_array_equal(spec["interface"]["high"], iface.high)
    tm = spec["timing"]
    assert tm["decision_period_s"] == pytest.approx({"apf": 2.0, "tcp_vel": 0.016}[action])
    assert tm["reference_period_s"] == pytest.approx({"apf": 0.01, "tcp_vel": 0.016}[action])
    # Observation layout: keys in order, offsets consistent, and they index the env's real observation.
    keys = [e["key"] for e in spec["observation"]["keys"]]
    assert keys == list(iface.obs_keys)
    td = env.reset()
    flat = td["observation"]
    assert spec["observation"]["dim"] == flat.shape[-1] == spec["policy"]["input_dim"]
    for e in spec["observation"]["keys"]:
        torch.testing.assert_close(flat[e["offset"]:e["offset"] + e["dim"]], td[e["key"]], atol=0, rtol=0)
    sc = spec["observation"]["scales"]
    assert (sc["length"], sc["force"], sc["torque"], sc["velocity"]) == (0.05, 10.0, 1.0, 0.03)
    # Reference bounds with the numbers of conf/env/peg_in_hole.yaml (the robot side of the world).
    ref = spec["reference"]
    assert (ref["v_max"], ref["l_max"]) == (0.03, 0.010)
    # ... which of them apply to this interface, and the integration rule it was trained with
    assert ref["applies"] == {"apf": ["v_max", "l_max"], "tcp_vel": ["v_max"]}[action] == list(iface.reference_bounds)
    assert ref["integration"] == "tick" and "at every control tick" in ref["law"]
    assert "xdot_d = sat_vmax((x_new - x_d) / dt)" in ref["law"]   # the velocity actually sent with x_d
    np.testing.assert_allclose(ref["workspace"]["low"], [-0.075, -0.075, -0.020], atol=1e-12)
    np.testing.assert_allclose(ref["workspace"]["high"], [0.075, 0.075, 0.060], atol=1e-12)
    np.testing.assert_allclose(np.array(ref["sim_nominal_hole_top"]) + ref["workspace"]["low"], base.sim.ws_low)
    assert spec["controller"]["stiffness"] == [1000.0, 1000.0, 1000.0]
    np.testing.assert_allclose(spec["controller"]["damping"], base.sim.controller.gains.damping())
    assert spec["versions"]["torch"] == torch.__version__ and spec["versions"]["parl"]
    assert spec["source"]["checkpoint"] == "best" and spec["policy"]["export_check"]["max_abs_error"] <= 1e-6


def test_cli(runs, tmp_path, capsys):
    out = tmp_path / "cli"
    assert export_main([str(runs["tcp_vel"]), "--checkpoint", "last", "--out", str(out)]) == 0
    assert all((out / f).is_file() for f in ("policy.pt2", "policy.json", "policy.safetensors"))
    assert "tcp_vel policy (15 -> 3)" in capsys.readouterr().out
    assert export_main([str(tmp_path / "nothing_here")]) == 2
    assert "no such checkpoint" in capsys.readouterr().err


# The exported files as a robot PC without TorchRL sees them: torchrl, tensordict, hydra and omegaconf
# cannot be imported (a meta-path finder refuses them); the runtime's loader (weights as data) and
# the torch.export program (for a C++ PC; our own file here) both run on torch alone.
_NO_TORCHRL = """
import importlib.abc, json, sys
BLOCKED = ("torchrl", "tensordict", "hydra", "omegaconf", "gymnasium")
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in BLOCKED:
            raise ImportError(f"blocked: {name}")
sys.meta_path.insert(0, Block())
import torch
from parl.deploy.runtime import load_artifact
art = sys.argv[1]
spec, policy = load_artifact(art)
program = torch.export.load(art + "/policy.pt2").module()
obs = torch.load(art + "/obs.pt")
with torch.no_grad():
    a = policy(obs)
    assert torch.equal(a, program(obs))
torch.save(a, art + "/actions.pt")
assert not any(m.split(".")[0] in BLOCKED for m in sys.modules), sorted(sys.modules)
print(spec["policy"]["input_dim"], spec["policy"]["output_dim"])
"""


@pytest.mark.parametrize("action", ["apf", "tcp_vel"])
def test_exported_policy_loads_and_runs_without_torchrl(runs, artifacts, action, tmp_path):
    import shutil
    art = tmp_path / "art"
    shutil.copytree(artifacts[action, "best"], art)
    _, env, actor = training_actor(runs[action], "best")
    D = env.observation_spec["observation"].shape[-1]
    obs = torch.randn(64, D, generator=torch.Generator().manual_seed(3))
    torch.save(obs, art / "obs.pt")
    p = subprocess.run([sys.executable, "-c", _NO_TORCHRL, str(art)], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]
    assert p.stdout.split() == [str(D), str(env.action_spec.shape[-1])]
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        ref = actor(TensorDict({"observation": obs}, batch_size=[64]))["action"]
    torch.testing.assert_close(torch.load(art / "actions.pt"), ref, atol=1e-6, rtol=0.0)
    # The blocker works: in the same interpreter setup, importing torchrl fails.
    probe = _NO_TORCHRL.split("import torch\n")[0] + "import torchrl\n"
    assert subprocess.run([sys.executable, "-c", probe], capture_output=True, timeout=60).returncode != 0
