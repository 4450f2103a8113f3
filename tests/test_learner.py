"""The learner seam (parl.agents.learner): `algo.name` picks a registered learner factory (algo.cls
imports one from outside parl, parl.plugins); the training loop and the exporter use only what it
builds. A learner defined outside parl (tests/external_learner/counting_sac.py) trains, resumes
and exports through the seam; algo.activation is a real choice."""
from __future__ import annotations

from pathlib import Path

import pytest
import torch
from omegaconf import OmegaConf
from tensordict import TensorDict
from torch import nn
from torchrl.envs.utils import ExplorationType, set_exploration_type

from parl.agents.learner import LEARNERS, build_learner, learner_factory
from parl.agents.sac_learner import SACLearner, make_sac_learner
from parl.config import compose, upgrade_config
from parl.envs.factory import make_env

EXT = Path(__file__).resolve().parent / "external_learner"
OUTSIDE = ["algo.name=counting_sac", "+algo.cls=counting_sac.make_counting_sac"]


@pytest.fixture
def counting(monkeypatch):
    """tests/external_learner/counting_sac importable; its registration removed afterwards."""
    monkeypatch.syspath_prepend(str(EXT))
    import counting_sac
    yield counting_sac
    LEARNERS.pop("counting_sac", None)


@pytest.mark.parametrize("algo,loss", [("sac", "FastSACLoss"), ("sac_torchrl", "SACLoss")])
def test_algo_groups_build_their_loss_through_the_seam(algo, loss):
    cfg = compose(["action=tcp_vel", f"algo={algo}", "algo.hidden_sizes=[8]"])
    assert cfg.algo.name == "sac" and "cls" not in cfg.algo and learner_factory(cfg.algo) is make_sac_learner
    learner = build_learner(cfg.algo, make_env(action="tcp_vel", seed=0))
    assert isinstance(learner, SACLearner) and type(learner.loss).__name__ == loss
    assert set(learner.state_dict()) == {"loss", "optimizer"}   # the checkpoint layout of older runs


@pytest.mark.parametrize("old,want", [
    ({"name": "sac", "lr": 1e-3}, {"name": "sac", "lr": 1e-3}),                       # before the learner seam
    ({"lr": 1e-3}, {"name": "sac", "lr": 1e-3}),
    ({"_target_": "parl.agents.sac_learner.make_sac_learner", "lr": 1e-3}, {"name": "sac", "lr": 1e-3}),
    ({"_target_": "mine.make", "lr": 1e-3}, {"name": "mine.make", "cls": "mine.make", "lr": 1e-3})])
def test_older_configs_name_their_learner_as_today(old, want):
    """algo._target_ (how runs before algo.name named the learner) and no name at all (before the
    seam) read as algo.name / algo.cls."""
    assert OmegaConf.to_container(upgrade_config(OmegaConf.create({"algo": old})).algo) == want


def test_a_stored_target_builds_the_same_learner_without_the_upgrade():
    """A config read from an older run dir that nobody upgraded (parl.export, the replay tools)
    still builds its learner; algo fields it lacks take the learner's defaults."""
    old = OmegaConf.create({"_target_": "parl.agents.sac_learner.make_sac_learner", "hidden_sizes": [8],
                            "gamma": 0.9, "tau": 0.1, "lr": 1e-3, "alpha_init": 1.0})
    assert learner_factory(old) is make_sac_learner
    assert build_learner(old, make_env(action="tcp_vel", seed=0))


def test_every_committed_run_config_builds_parls_sac_as_stored_and_upgraded():
    """The run dirs under docs/results (written with algo._target_, some before it) name SAC both
    as stored (parl.export, the replay tools) and after the upgrade a resume applies."""
    found = [OmegaConf.load(p) for p in sorted((EXT.parents[1] / "docs" / "results").rglob("config.yaml"))]
    configs = [c for c in found if "algo" in c]
    assert configs and any("_target_" in c.algo for c in configs)
    for c in configs:
        assert learner_factory(c.algo) is make_sac_learner
        algo = upgrade_config(c).algo
        assert algo.name == "sac" and "_target_" not in algo and "cls" not in algo


def test_unknown_and_refused_learners_name_the_field(monkeypatch):
    monkeypatch.delenv("PARL_ALLOW_CODE", raising=False)
    with pytest.raises(ValueError, match=r"algo.name='nope': unknown learner; allowed: (\w+, )*sac\b.*algo.cls"):
        learner_factory(OmegaConf.create({"name": "nope"}))
    with pytest.raises(ValueError, match=r"algo.cls='counting_sac.make_counting_sac' names code outside parl"):
        learner_factory(OmegaConf.create({"name": "counting_sac", "cls": "counting_sac.make_counting_sac"}))
    monkeypatch.setenv("PARL_ALLOW_CODE", "os")
    with pytest.raises(ValueError, match=r"algo.cls='os.sep': '/' is not a learner factory"):
        learner_factory(OmegaConf.create({"name": "x", "cls": "os.sep"}))
    with pytest.raises(ValueError, match=r"algo.name='sac' is already the learner parl.agents.sac_learner"):
        learner_factory(OmegaConf.create({"name": "sac", "cls": "os.getcwd"}))


def test_a_registered_learner_keeps_its_name(counting, monkeypatch):
    monkeypatch.setenv("PARL_ALLOW_CODE", "counting_sac")
    with pytest.raises(ValueError, match=r"registers itself as 'counting_sac', not algo.name='other'"):
        learner_factory(OmegaConf.create({"name": "other", "cls": "counting_sac.make_counting_sac"}))
    assert learner_factory(OmegaConf.create({"name": "counting_sac"})) is counting.make_counting_sac


@pytest.mark.parametrize("activation,cls", [("relu", nn.ReLU), ("tanh", nn.Tanh), ("elu", nn.ELU)])
def test_activation_is_used_by_actor_critics_and_the_deterministic_policy(activation, cls):
    cfg = compose(["action=tcp_vel", f"algo.activation={activation}", "algo.hidden_sizes=[16,16]"])
    torch.manual_seed(0)
    learner = build_learner(cfg.algo, make_env(action="tcp_vel", seed=0))
    acts = {type(m) for m in learner.policy.modules() if type(m) in (nn.ReLU, nn.Tanh, nn.ELU)}
    assert acts == {cls}
    assert {type(m) for m in learner.loss.qvalue_network.modules() if type(m) in (nn.ReLU, nn.Tanh, nn.ELU)} == {cls}
    obs = 3.0 * torch.randn(32, 15)
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        ref = learner.policy(TensorDict({"observation": obs}, batch_size=[32]))["action"]
        got = learner.deterministic_policy()(obs)
    torch.testing.assert_close(got, ref, atol=1e-6, rtol=0.0)
    assert learner.export_description()["activation"] == activation


def test_bad_activation_names_the_field_and_the_choices():
    from parl.agents.sac import make_actor_critic
    with pytest.raises(ValueError, match=r"algo.activation='gelu': allowed: relu, tanh, elu"):
        make_actor_critic(make_env(action="tcp_vel", seed=0), (8,), "gelu")


def test_a_learner_from_outside_the_package_trains_resumes_and_exports(tmp_path, counting):
    """algo.cls naming tests/external_learner's factory: the loop and parl.export reach the
    learner only through the seam's methods (counted), and the run is the one algo=sac gives."""
    import csv

    from parl.export import export
    from parl.training.loop import train

    calls = counting.CALLS
    ov = ["action=tcp_vel", "experiment=smoke", "budget.amount=1000", "eval.every=500"]
    calls.clear()
    outside = compose(ov + OUTSIDE)
    s = train(outside, tmp_path / "outside")
    assert calls["update"] == s["updates"] > 0 and calls["deterministic_policy"] >= 2
    assert calls["state_dict"] >= 2 and calls["sync_policy"] >= 1
    train(compose(ov), tmp_path / "sac")
    rows = lambda d, f: [{k: v for k, v in r.items() if k != "wall_time"}  # noqa: E731
                         for r in csv.DictReader(open(d / f))]
    for f in ("train.csv", "eval.csv"):
        assert rows(tmp_path / "outside", f) == rows(tmp_path / "sac", f)
    # resume: the counters say the budget is spent; a longer budget continues from checkpoint.pt
    calls.clear()
    more = compose(ov + OUTSIDE + ["budget.amount=1200"])
    train(more, tmp_path / "outside")
    assert calls["load_state_dict"] == 1
    calls.clear()
    out = export(tmp_path / "outside", "last", tmp_path / "art")
    assert (out / "policy.pt2").is_file()
    assert calls["load_state_dict"] == 1 and calls["deterministic_policy"] == 1 and calls["export_description"] == 1
