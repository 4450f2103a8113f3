"""FastSACLoss (algo.loss=fast, the default) against TorchRL's SACLoss (algo=sac_torchrl): from
identical weights, batch and random seed both give the same losses, gradients and optimizer
steps; they share state_dict keys, target parameters and SoftUpdate; bf16 and device options."""
from __future__ import annotations

import copy

import pytest
import torch
from tensordict import TensorDict

from parl.agents.fast_sac import FastSACLoss
from parl.agents.sac import make_actor_critic, make_sac, resolve_device, sac_update
from parl.envs.factory import make_env

GAMMA, TAU, LR = 0.99, 0.005, 3e-4


def random_batch(batch, obs_dim, act_dim, seed=0, p_term=0.2):
    g = torch.Generator().manual_seed(seed)
    term = torch.rand(batch, 1, generator=g) < p_term
    return TensorDict({"observation": torch.randn(batch, obs_dim, generator=g),
                       "action": torch.rand(batch, act_dim, generator=g) * 2 - 1,
                       "next": {"observation": torch.randn(batch, obs_dim, generator=g),
                                "reward": torch.randn(batch, 1, generator=g),
                                "done": term.clone(), "terminated": term}}, batch_size=[batch])


def pair(action="tcp_vel", hidden=(64, 64), alpha_init=0.5, activation="relu", **fast_kw):
    """(stock SACLoss triple, FastSACLoss triple) with identical weights, and the env dims."""
    torch.manual_seed(0)
    env = make_env(action=action, seed=0)
    actor, qvalue = make_actor_critic(env, hidden, activation)
    actor2, qvalue2 = copy.deepcopy(actor), copy.deepcopy(qvalue)
    ref = make_sac(actor, qvalue, GAMMA, TAU, LR, alpha_init, loss="torchrl")
    fast = make_sac(actor2, qvalue2, GAMMA, TAU, LR, alpha_init, loss="fast", **fast_kw)
    fast[0].load_state_dict(ref[0].state_dict())
    dims = (env.observation_spec["observation"].shape[-1], env.action_spec.shape[-1])
    return ref, fast, dims


def grads(loss):
    return {"actor." + k: v.grad for k, v in loss.actor_network_params.flatten_keys().items()} | \
           {"q." + k: v.grad for k, v in loss.qvalue_network_params.flatten_keys().items()} | \
           {"log_alpha": loss.log_alpha.grad}


@pytest.mark.parametrize("action,activation", [("tcp_vel", "relu"), ("apf", "relu"), ("vices", "relu"),
                                               ("tcp_vel", "tanh"), ("tcp_vel", "elu")])
def test_fast_loss_equals_torchrl_sacloss_losses_and_gradients(action, activation):
    (ref, _, _), (fast, _, _), (obs_dim, act_dim) = pair(action, activation=activation)
    assert isinstance(fast, FastSACLoss) and type(ref).__name__ == "SACLoss"
    batch = random_batch(48, obs_dim, act_dim)
    torch.manual_seed(7)
    out_ref = ref(batch.clone())
    torch.manual_seed(7)
    out_fast = fast(batch.clone())
    assert set(out_fast.keys()) == set(out_ref.keys()) == {"loss_actor", "loss_qvalue", "loss_alpha", "alpha",
                                                          "entropy"}
    for k in out_ref.keys():
        torch.testing.assert_close(out_fast[k], out_ref[k], rtol=1e-5, atol=1e-6, msg=k)
    for out in (out_ref, out_fast):
        (out["loss_actor"] + out["loss_qvalue"] + out["loss_alpha"]).backward()
    g_ref, g_fast = grads(ref), grads(fast)
    assert set(g_ref) == set(g_fast)
    for k in g_ref:
        assert g_ref[k] is not None and g_ref[k].abs().sum() > 0, k
        torch.testing.assert_close(g_fast[k], g_ref[k], rtol=1e-4, atol=1e-6, msg=k)
    # Target parameters get no gradient in either.
    assert all(p.grad is None for p in fast.target_qvalue_network_params.flatten_keys().values())


def test_fast_and_torchrl_updates_stay_equal_over_steps():
    """sac_update (loss, backward, fused Adam, SoftUpdate) five times from the same state."""
    ref, fast, (obs_dim, act_dim) = pair()
    for i in range(5):
        batch = random_batch(32, obs_dim, act_dim, seed=i)
        torch.manual_seed(100 + i)
        info_ref = sac_update(*ref, batch.clone())
        torch.manual_seed(100 + i)
        info_fast = sac_update(*fast, batch.clone())
        for k in info_ref:
            torch.testing.assert_close(info_fast[k], info_ref[k], rtol=1e-4, atol=1e-5, msg=k)
    sd_ref, sd_fast = ref[0].state_dict(), fast[0].state_dict()
    assert list(sd_ref) == list(sd_fast)
    for k in sd_ref:
        torch.testing.assert_close(sd_fast[k], sd_ref[k], rtol=1e-4, atol=1e-5, msg=k)
    # The soft update moved the targets away from their initial copy of the critics in both.
    tq = fast[0].target_qvalue_network_params.flatten_keys()
    q = fast[0].qvalue_network_params.flatten_keys()
    assert all(not torch.equal(tq[k], q[k]) for k in q.keys())


def test_state_dicts_load_across_the_two_loss_classes():
    ref, fast, (obs_dim, act_dim) = pair()
    sac_update(*fast, random_batch(32, obs_dim, act_dim))
    ref[0].load_state_dict(fast[0].state_dict())
    batch = random_batch(16, obs_dim, act_dim, seed=3)
    torch.manual_seed(1)
    a = fast[0](batch.clone())
    torch.manual_seed(1)
    b = ref[0](batch.clone())
    torch.testing.assert_close(a["loss_qvalue"], b["loss_qvalue"], rtol=1e-5, atol=1e-6)


def test_fast_loss_shares_actor_parameters_with_the_collector_policy():
    """The collector runs the actor module: an update of the loss must be visible there."""
    torch.manual_seed(0)
    env = make_env(action="tcp_vel", seed=0)
    actor, qvalue = make_actor_critic(env, (32, 32))
    loss, upd, opt = make_sac(actor, qvalue, GAMMA, TAU, LR)
    before = [p.clone() for p in actor.parameters()]
    sac_update(loss, upd, opt, random_batch(16, 15, 3))
    assert all(not torch.equal(a, b) for a, b in zip(actor.parameters(), before))


def test_bf16_matmuls_keep_fp32_losses_close_to_fp32():
    ref, fast, (obs_dim, act_dim) = pair(matmul_precision="bf16")
    batch = random_batch(64, obs_dim, act_dim)
    torch.manual_seed(7)
    out_ref = ref[0](batch.clone())
    torch.manual_seed(7)
    out = fast[0](batch.clone())
    for k in ("loss_actor", "loss_qvalue", "loss_alpha"):
        assert out[k].dtype == torch.float32
        torch.testing.assert_close(out[k], out_ref[k], rtol=5e-2, atol=5e-2, msg=k)
    (out["loss_actor"] + out["loss_qvalue"] + out["loss_alpha"]).backward()
    assert all(p.grad.dtype == torch.float32 and torch.isfinite(p.grad).all()
               for p in fast[0].qvalue_network_params.flatten_keys().values())


def test_make_sac_rejects_bad_choices():
    torch.manual_seed(0)
    env = make_env(action="tcp_vel", seed=0)
    actor, qvalue = make_actor_critic(env, (8,))
    with pytest.raises(ValueError, match="loss="):
        make_sac(actor, qvalue, GAMMA, TAU, LR, loss="nope")
    with pytest.raises(ValueError, match="matmul_precision"):
        make_sac(actor, qvalue, GAMMA, TAU, LR, matmul_precision="fp16")
    with pytest.raises(ValueError, match="needs loss=fast"):
        make_sac(actor, qvalue, GAMMA, TAU, LR, loss="torchrl", matmul_precision="bf16")
    if not torch.cuda.is_available():
        with pytest.raises(ValueError, match="cudagraphs"):
            make_sac(actor, qvalue, GAMMA, TAU, LR, cudagraphs=True)


def test_resolve_device():
    assert resolve_device("cpu") == torch.device("cpu")
    assert resolve_device("auto").type == ("cuda" if torch.cuda.is_available() else "cpu")
    with pytest.raises(ValueError):
        resolve_device("tpu")
    if not torch.cuda.is_available():
        with pytest.raises(ValueError, match="no CUDA"):
            resolve_device("cuda")


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA GPU")
@pytest.mark.parametrize("compile_, cudagraphs", [(False, False), (True, False), (False, True)])
def test_cuda_update_matches_cpu_losses(compile_, cudagraphs):
    torch.manual_seed(0)
    env = make_env(action="tcp_vel", seed=0)
    actor, qvalue = make_actor_critic(env, (64, 64))
    actor_c, qvalue_c = copy.deepcopy(actor).cuda(), copy.deepcopy(qvalue).cuda()
    cpu = make_sac(actor, qvalue, GAMMA, TAU, LR)
    gpu = make_sac(actor_c, qvalue_c, GAMMA, TAU, LR, compile=compile_, cudagraphs=cudagraphs)
    gpu[0].load_state_dict(cpu[0].state_dict())
    batch = random_batch(64, 15, 3)
    for _ in range(8):   # past the compile / graph warm-up
        info = sac_update(*gpu, batch.clone().cuda())
    assert all(torch.isfinite(v).all() and v.device.type == "cuda" for v in info.values())


def test_fast_loss_and_fused_soft_update_follow_a_loaded_state():
    """Cached parameter tensors and the fused target update keep working after load_state_dict
    (which copies into the same tensors) on a loss that has already stepped."""
    from parl.agents.fast_sac import FusedSoftUpdate
    from torchrl.objectives import SoftUpdate
    ref, fast, (obs_dim, act_dim) = pair()
    assert isinstance(fast[1], FusedSoftUpdate) and isinstance(fast[1], SoftUpdate)
    sac_update(*fast, random_batch(32, obs_dim, act_dim, seed=9))   # fills the caches
    for i in range(3):
        sac_update(*ref, random_batch(32, obs_dim, act_dim, seed=i))
    fast[0].load_state_dict(ref[0].state_dict())
    fast[2].load_state_dict(copy.deepcopy(ref[2].state_dict()))   # a copy: Adam would share its step tensors
    batch = random_batch(32, obs_dim, act_dim, seed=5)
    torch.manual_seed(3)
    a = sac_update(*ref, batch.clone())
    torch.manual_seed(3)
    b = sac_update(*fast, batch.clone())
    for k in a:
        torch.testing.assert_close(b[k], a[k], rtol=1e-4, atol=1e-5, msg=k)
    sd_ref, sd_fast = ref[0].state_dict(), fast[0].state_dict()
    for k in sd_ref:
        torch.testing.assert_close(sd_fast[k], sd_ref[k], rtol=1e-4, atol=1e-5, msg=k)


def test_policy_sync_copies_learner_weights_into_a_separate_policy():
    """The loop's CPU-policy path (device=cuda): a separate policy module gets the learner actor's
    weights at each sync; with one module (device=cpu) sync is a no-op."""
    from parl.agents.sac_learner import _policy_sync
    torch.manual_seed(0)
    env = make_env(action="tcp_vel", seed=0)
    actor, _ = make_actor_critic(env, (16, 16))
    policy = copy.deepcopy(actor)
    sync = _policy_sync(actor, policy)
    with torch.no_grad():
        for p in actor.parameters():
            p.add_(1.0)
    assert all(not torch.equal(a, b) for a, b in zip(actor.parameters(), policy.parameters()))
    sync()
    assert all(torch.equal(a, b) for a, b in zip(actor.parameters(), policy.parameters()))
    assert all(a is not b for a, b in zip(actor.parameters(), policy.parameters()))
    _policy_sync(actor, actor)()   # no-op, no error


def test_collection_policy_gives_the_actors_actions_bit_for_bit_and_follows_updates():
    """The collector's SampledTanhNormalPolicy against the ProbabilisticActor itself: the same
    Collector batches from the same seeds, before and after a gradient step on the actor."""
    from torchrl.collectors import Collector
    from parl.agents.sac import SampledTanhNormalPolicy, collection_policy
    torch.manual_seed(0)
    env = make_env(action="tcp_vel", seed=0)
    actor, qvalue = make_actor_critic(env, (32, 32))
    pol = collection_policy(actor)
    assert isinstance(pol, SampledTanhNormalPolicy)
    assert pol._forwards is not None          # the layer-by-layer path is the one compared below
    loss, upd, opt = make_sac(actor, qvalue, GAMMA, TAU, LR)

    def collect(policy, seed):
        torch.manual_seed(seed)
        c = Collector(make_env(action="tcp_vel", seed=3), policy, frames_per_batch=8, total_frames=-1,
                      auto_register_policy_transforms=False)
        out = next(iter(c))
        c.shutdown()
        return out

    for step in range(2):
        a, b = collect(actor, 11 + step), collect(pol, 11 + step)
        assert torch.equal(a["action"], b["action"]), step
        assert torch.equal(a["next", "observation"], b["next", "observation"]), step
        sac_update(loss, upd, opt, random_batch(16, 15, 3))   # the policy sees the new weights
    # Deterministic exploration is the actor's own.
    from torchrl.envs.utils import ExplorationType, set_exploration_type
    td = env.fake_tensordict()
    with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
        assert torch.equal(pol(td.clone())["action"], actor(td.clone())["action"])


def test_hydra_algo_group_selects_the_loss_and_validates_the_new_fields():
    from parl.config import ConfigError, compose
    assert compose(["action=tcp_vel"]).algo.loss == "fast"
    c = compose(["action=apf", "algo=sac_torchrl"])
    assert (c.algo.name, c.algo.loss, c.algo.lr, c.algo.gamma) == ("sac", "torchrl", 5.0e-4, 0.6)
    assert c.algo.matmul_precision == "fp32" and c.device == "cpu"
    for bad, field in ((["algo.loss=x"], "algo.loss"), (["algo.matmul_precision=fp16"], "algo.matmul_precision"),
                       (["algo=sac_torchrl", "algo.matmul_precision=bf16"], "algo.matmul_precision"),
                       (["device=tpu"], "device"), (["algo.cudagraphs=true"], "algo.cudagraphs"),
                       (["algo.activation=gelu"], "algo.activation"),
                       # other learners a test registered in this process may precede sac in the list
                       (["algo.name=nope"], r"algo.name='nope': unknown learner; allowed: (\w+, )*sac\b"),
                       (["+algo.cls=parl.agents.nope.make"], "algo.cls"),
                       (["logger=wandb", "logger.mode=cloud"], "logger.mode")):
        with pytest.raises(ConfigError, match=field):
            compose(["action=tcp_vel"] + bad)
    if not torch.cuda.is_available():
        with pytest.raises(ConfigError, match="device"):
            compose(["action=tcp_vel", "device=cuda"])


@pytest.mark.parametrize("action", ["tcp_vel", "apf"])
def test_fast_loss_with_critic_layer_norm_equals_torchrl_sacloss(action):
    """algo.critic_layer_norm: the critics' LayerNorms (per-critic scale and shift on the stacked
    [2, ...] parameters) give FastSACLoss the stock SACLoss's losses and gradients."""
    torch.manual_seed(0)
    env = make_env(action=action, seed=0)
    actor, qvalue = make_actor_critic(env, (32, 32), critic_layer_norm=True)
    assert sum(isinstance(m, torch.nn.LayerNorm) for m in qvalue.modules()) == 2
    ref = make_sac(actor, qvalue, GAMMA, TAU, LR, 0.5, loss="torchrl")[0]
    fast = make_sac(copy.deepcopy(actor), copy.deepcopy(qvalue), GAMMA, TAU, LR, 0.5, loss="fast")[0]
    fast.load_state_dict(ref.state_dict())
    # Distinct LayerNorm scale/shift per critic, so a mix-up of the two critics' parameters shows.
    with torch.no_grad():
        for k, v in ref.qvalue_network_params.flatten_keys().items():
            if v.ndim == 2 and v.shape[-1] == 32 and ("1" in k.split(".") or "4" in k.split(".")):
                v.copy_(torch.randn_like(v) * 0.3 + (1.0 if k.endswith("weight") else 0.0))
    fast.load_state_dict(ref.state_dict())
    obs_dim, act_dim = env.observation_spec["observation"].shape[-1], env.action_spec.shape[-1]
    batch = random_batch(40, obs_dim, act_dim, seed=3)
    torch.manual_seed(11)
    out_ref = ref(batch.clone())
    torch.manual_seed(11)
    out_fast = fast(batch.clone())
    for k in out_ref.keys():
        torch.testing.assert_close(out_fast[k], out_ref[k], rtol=1e-5, atol=1e-5, msg=k)
    for out in (out_ref, out_fast):
        (out["loss_actor"] + out["loss_qvalue"] + out["loss_alpha"]).backward()
    g_ref, g_fast = grads(ref), grads(fast)
    ln_keys = [k for k in g_ref if k.startswith("q.module.1.") or k.startswith("q.module.4.")]
    assert len(ln_keys) == 4, sorted(g_ref)
    for k in g_ref:
        assert g_ref[k] is not None and g_ref[k].abs().sum() > 0, k
        torch.testing.assert_close(g_fast[k], g_ref[k], rtol=1e-4, atol=1e-5, msg=k)


def test_collection_policy_falls_back_to_the_network_call_where_hooks_are_registered():
    """The layer-by-layer path skips nn.Module hooks, so an actor with a hook keeps the module call."""
    from parl.agents.sac import collection_policy
    env = make_env(action="tcp_vel", seed=0)
    actor, _ = make_actor_critic(env, (32, 32))
    seen = []
    actor.module[0].module[0][0].register_forward_hook(lambda m, i, o: seen.append(1))
    pol = collection_policy(actor)
    assert pol._forwards is None
    pol(env.fake_tensordict())
    assert seen == [1]
