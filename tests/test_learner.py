"""The learner seam (parl.agents.learner): conf/algo names a `_target_` factory; the training
loop and the exporter use only what it builds. A learner defined outside parl trains and exports
through the seam; algo.activation is a real choice."""
from __future__ import annotations

import pytest
import torch
from omegaconf import OmegaConf
from tensordict import TensorDict
from torch import nn
from torchrl.envs.utils import ExplorationType, set_exploration_type

from parl.agents.learner import DEFAULT_FACTORY, build_learner
from parl.agents.sac_learner import SACLearner, make_sac_learner
from parl.config import compose, upgrade_config
from parl.envs.factory import make_env

CALLS: dict[str, int] = {}


class CountingLearner(SACLearner):
    """SAC as a learner from outside the package would be: counts what the loop calls."""

    def __getattribute__(self, name):
        if name in ("update", "sync_policy", "state_dict", "load_state_dict", "deterministic_policy",
                    "export_description"):
            CALLS[name] = CALLS.get(name, 0) + 1
        return super().__getattribute__(name)


def make_counting_learner(algo, env, device):
    sac = make_sac_learner(algo, env, device)
    sac.__class__ = CountingLearner
    return sac


@pytest.mark.parametrize("algo,loss", [("sac", "FastSACLoss"), ("sac_torchrl", "SACLoss")])
def test_algo_groups_build_their_loss_through_the_seam(algo, loss):
    cfg = compose(["action=tcp_vel", f"algo={algo}", "algo.hidden_sizes=[8]"])
    assert cfg.algo._target_ == DEFAULT_FACTORY
    learner = build_learner(cfg.algo, make_env(action="tcp_vel", seed=0))
    assert isinstance(learner, SACLearner) and type(learner.loss).__name__ == loss
    assert set(learner.state_dict()) == {"loss", "optimizer"}   # the checkpoint layout of older runs


def test_old_configs_get_the_sac_factory_and_lose_removed_fields():
    old = OmegaConf.create({"algo": {"name": "sac", "lr": 1e-3}})
    new = upgrade_config(old)
    assert new.algo._target_ == DEFAULT_FACTORY and "name" not in new.algo
    assert build_learner(OmegaConf.create({"hidden_sizes": [8], "gamma": 0.9, "tau": 0.1, "lr": 1e-3,
                                           "alpha_init": 1.0}), make_env(action="tcp_vel", seed=0))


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


def test_a_learner_from_outside_the_package_trains_resumes_and_exports(tmp_path):
    """algo._target_ pointing at this test module: the loop and parl.export reach the learner only
    through the seam's methods (counted), and the run is the one algo=sac gives."""
    import csv

    from parl.export import export
    from parl.training.loop import train

    ov = ["action=tcp_vel", "experiment=smoke", "budget.amount=1000", "eval.every=500"]
    CALLS.clear()
    outside = compose(ov + [f"algo._target_={__name__}.make_counting_learner"])
    s = train(outside, tmp_path / "outside")
    assert CALLS["update"] == s["updates"] > 0 and CALLS["deterministic_policy"] >= 2
    assert CALLS["state_dict"] >= 2 and CALLS["sync_policy"] >= 1
    train(compose(ov), tmp_path / "sac")
    rows = lambda d, f: [{k: v for k, v in r.items() if k != "wall_time"}  # noqa: E731
                         for r in csv.DictReader(open(d / f))]
    for f in ("train.csv", "eval.csv"):
        assert rows(tmp_path / "outside", f) == rows(tmp_path / "sac", f)
    # resume: the counters say the budget is spent; a longer budget continues from checkpoint.pt
    CALLS.clear()
    more = compose(ov + [f"algo._target_={__name__}.make_counting_learner", "budget.amount=1200"])
    train(more, tmp_path / "outside")
    assert CALLS["load_state_dict"] == 1
    CALLS.clear()
    out = export(tmp_path / "outside", "last", tmp_path / "art")
    assert (out / "policy.pt2").is_file()
    assert CALLS["load_state_dict"] == 1 and CALLS["deterministic_policy"] == 1 and CALLS["export_description"] == 1
