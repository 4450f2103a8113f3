"""SAC from TorchRL parts, built from the env's specs so a new interface needs no code here.

The loss is `FastSACLoss` (parl.agents.fast_sac: a SACLoss subclass with a plain-tensor forward,
the default, algo.loss=fast) or TorchRL's stock `SACLoss` (algo=sac_torchrl, algo.loss=torchrl);
both have the same parameters, state_dict, target parameters and SoftUpdate, and give the same
losses and gradients from the same weights, batch and seed (tests/test_fast_sac.py).
"""
from __future__ import annotations

import torch
from tensordict.nn import CudaGraphModule, InteractionType, TensorDictModuleBase
from tensordict.nn.distributions import NormalParamExtractor
from torch import nn
from torchrl._utils import compile_with_warmup
from torchrl.envs.utils import ExplorationType, exploration_type, set_exploration_type
from torchrl.modules import MLP, ProbabilisticActor
from torchrl.modules.distributions import TanhNormal
from torchrl.objectives import SACLoss, SoftUpdate, group_optimizers

from parl.agents.fast_sac import FastSACLoss, FusedSoftUpdate
from parl.agents.sac_config import ACTIVATIONS as ACTIVATION_NAMES
from parl.agents.sac_config import LOSSES, MATMUL_PRECISIONS  # noqa: F401 - the loss choices, used below
from parl.agents.device import DEVICES, resolve_device  # noqa: F401  (re-exported: the device is any learner's)
from parl.agents.tensor_outputs import TensorOutputModule, TensorOutputValueOperator

# algo.activation: the hidden-layer nonlinearity of the actor and the critics (the names: sac_config)
ACTIVATIONS = {"relu": nn.ReLU, "tanh": nn.Tanh, "elu": nn.ELU}
if tuple(ACTIVATIONS) != ACTIVATION_NAMES:   # the config's choices and the modules built for them
    raise ImportError("parl.agents.sac_config.ACTIVATIONS must name parl.agents.sac.ACTIVATIONS' modules")


def activation_class(name: str) -> type[nn.Module]:
    if name not in ACTIVATIONS:
        raise ValueError(f"algo.activation={name!r}: allowed: {', '.join(ACTIVATIONS)}")
    return ACTIVATIONS[name]


def make_actor_critic(env, hidden_sizes=(256, 256), activation: str = "relu", critic_layer_norm: bool = False
                      ) -> tuple[ProbabilisticActor, TensorOutputValueOperator]:
    """TanhNormal actor on [-1, 1] and one Q network (SACLoss makes the twin), both MLPs of
    `hidden_sizes` with `activation` (ACTIVATIONS), shaped by the env's specs. critic_layer_norm:
    a LayerNorm after each hidden Linear of the critic (Linear, LayerNorm, activation), which
    bounds how far the critic can extrapolate (docs/design.md, "Critic divergence")."""
    act = activation_class(activation)
    action_spec = env.action_spec_unbatched
    n_act = action_spec.shape[-1]
    net = nn.Sequential(MLP(num_cells=list(hidden_sizes), out_features=2 * n_act, activation_class=act),
                        NormalParamExtractor(scale_mapping="biased_softplus_1.0", scale_lb=1e-4))
    actor = ProbabilisticActor(
        module=TensorOutputModule(net, in_keys=["observation"], out_keys=["loc", "scale"]),
        spec=action_spec, in_keys=["loc", "scale"], distribution_class=TanhNormal,
        distribution_kwargs={"low": action_spec.space.low, "high": action_spec.space.high, "tanh_loc": False},
        default_interaction_type=InteractionType.RANDOM, return_log_prob=False)
    norm = ({"norm_class": nn.LayerNorm, "norm_kwargs": [{"normalized_shape": int(h)} for h in hidden_sizes]}
            if critic_layer_norm else {})
    qvalue = TensorOutputValueOperator(module=MLP(num_cells=list(hidden_sizes), out_features=1, activation_class=act,
                                                  **norm), in_keys=["action", "observation"])
    with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
        td = env.fake_tensordict()
        actor(td)
        qvalue(td)
    return actor, qvalue


def make_sac(actor, qvalue, gamma: float, tau: float, lr: float, alpha_init: float = 1.0, *,
             loss: str = "fast", matmul_precision: str = "fp32", compile: bool = False,
             cudagraphs: bool = False):
    """(loss module, SoftUpdate, optimizer) on the device of actor/qvalue.

    loss: fast (FastSACLoss) | torchrl (SACLoss). matmul_precision: fp32 | bf16 (FastSACLoss only:
    bf16 autocast around the network matmuls). compile / cudagraphs: wrap the whole update step
    (loss, backward, Adam, target update) in torch.compile / tensordict's CudaGraphModule, as
    TorchRL's SAC example does; cudagraphs needs CUDA (the optimizer is then capturable)."""
    if loss not in LOSSES:
        raise ValueError(f"loss={loss!r}: allowed {LOSSES}")
    if matmul_precision not in MATMUL_PRECISIONS:
        raise ValueError(f"matmul_precision={matmul_precision!r}: allowed {MATMUL_PRECISIONS}")
    if loss == "torchrl" and matmul_precision != "fp32":
        raise ValueError("matmul_precision=bf16 needs loss=fast (the stock SACLoss runs in fp32)")
    kw = dict(actor_network=actor, qvalue_network=qvalue, num_qvalue_nets=2, loss_function="l2",
              delay_actor=False, delay_qvalue=True, alpha_init=alpha_init)
    mod = FastSACLoss(matmul_precision=matmul_precision, **kw) if loss == "fast" else SACLoss(**kw)
    mod.make_value_estimator(gamma=gamma)
    # FastSACLoss: the same SoftUpdate, its step as one foreach lerp; the stock path keeps TorchRL's.
    target_updater = (FusedSoftUpdate if loss == "fast" else SoftUpdate)(mod, tau=tau)
    device = mod.log_alpha.device
    if cudagraphs and device.type != "cuda":
        raise ValueError("cudagraphs=True needs the networks on CUDA")
    critic_params = list(mod.qvalue_network_params.flatten_keys().values())
    actor_params = list(mod.actor_network_params.flatten_keys().values())
    # fused: one kernel per parameter group instead of a Python loop over tensors (~5 % of an update)
    optimizer = group_optimizers(*(torch.optim.Adam(p, lr=lr, fused=True, capturable=cudagraphs)
                                   for p in (actor_params, critic_params, [mod.log_alpha])))
    if compile or cudagraphs:
        step = _make_step(mod, target_updater, optimizer)
        if compile:
            step = compile_with_warmup(step, mode="default" if cudagraphs else "reduce-overhead", warmup=1)
        if cudagraphs:
            step = CudaGraphModule(step, in_keys=[], out_keys=[], warmup=5)
        mod.__dict__["_parl_update_step"] = step   # plain attribute: not a submodule, not in state_dict
    return mod, target_updater, optimizer


def _make_step(loss, target_updater, optimizer):
    def step(batch):
        out = loss(batch)
        (out["loss_actor"] + out["loss_qvalue"] + out["loss_alpha"]).backward()
        optimizer.step()
        optimizer.zero_grad(set_to_none=True)
        target_updater.step()
        return out.detach()
    return step


def sac_update(loss, target_updater, optimizer, batch) -> dict[str, torch.Tensor]:
    """One gradient step on actor, critics and temperature, then the target soft update. Returns
    detached 0-d tensors (no device sync here: call float() when logging): loss_actor,
    loss_qvalue, alpha and q_policy."""
    step = loss.__dict__.get("_parl_update_step")
    if step is not None:
        if batch.device is not None and batch.device.type == "cuda":
            torch.compiler.cudagraph_mark_step_begin()
        out = step(batch).clone()
    else:
        out = loss(batch)
        total = out["loss_actor"] + out["loss_qvalue"] + out["loss_alpha"]
        optimizer.zero_grad(set_to_none=True)
        total.backward()
        optimizer.step()
        target_updater.step()
    # q_policy: the batch mean of min(Q1, Q2) at the policy's actions, from the actor loss
    # (mean(alpha log pi - min Q)) and the entropy (-mean(log pi)) of the same draw.
    q_policy = -(out["alpha"] * out["entropy"] + out["loss_actor"])
    return {"loss_actor": out["loss_actor"].detach(), "loss_qvalue": out["loss_qvalue"].detach(),
            "alpha": out["alpha"].detach(), "q_policy": q_policy.detach()}


class SampledTanhNormalPolicy(TensorDictModuleBase):
    """The collector's view of parl's actor: under RANDOM exploration (the collector's), the action
    tanh(loc + scale * eps), clamped like TanhNormal's safe tanh, from the actor's own network
    (shared parameters: every update is seen), without building a TanhNormal and its TensorDicts
    per decision (~4x the cost of the network at batch 1). With the same torch seed the actions are
    bit-identical to the actor's (TanhNormal.sample draws torch.normal(loc, scale): the same stream;
    tests/test_fast_sac.py). Any other exploration type is handed to the actor itself."""

    def __init__(self, actor: ProbabilisticActor):
        super().__init__()
        self.in_keys, self.out_keys = ["observation"], ["action"]
        self.actor = actor
        self.net = actor.module[0].module   # Sequential(MLP, NormalParamExtractor): obs -> (loc, scale)
        self._lim = 1.0 - torch.finfo(torch.float32).resolution
        # The network's leaf layers' forward methods, called in order: the same arithmetic as
        # self.net(obs) without nn.Module.__call__'s hook handling per layer (~35 of the network's
        # ~110 us at batch 1). Only for a plain chain of layers without hooks; else self.net.
        # Hooks registered after construction would be skipped: none are (checked here once).
        mlp, head = self.net
        layers = list(mlp.children()) if isinstance(mlp, MLP) and not mlp._reshape_out else []
        plain = bool(layers) and all(not list(m.children()) for m in layers) and not _has_hooks(self.net)
        self._forwards = [m.forward for m in layers] + [head.forward] if plain else None

    def _loc_scale(self, obs):
        if self._forwards is None:
            return self.net(obs)
        x = obs
        for f in self._forwards[:-1]:
            x = f(x)
        return self._forwards[-1](x)

    def forward(self, tensordict):
        if exploration_type() not in (ExplorationType.RANDOM, None):
            return self.actor(tensordict)
        with torch.no_grad():
            loc, scale = self._loc_scale(tensordict.get("observation"))
            action = torch.tanh(torch.normal(loc, scale)).clamp_(-self._lim, self._lim)
        tensordict.set("action", action)
        return tensordict


def _has_hooks(module: nn.Module) -> bool:
    return any(m._forward_hooks or m._forward_pre_hooks for m in module.modules()) or bool(
        nn.modules.module._global_forward_hooks or nn.modules.module._global_forward_pre_hooks)


def collection_policy(actor):
    """SampledTanhNormalPolicy for an actor built by make_actor_critic (TanhNormal on [-1, 1],
    no tanh_loc), else the actor itself."""
    try:
        dkw = actor.module[1].distribution_kwargs
        ok = (actor.module[1].distribution_class is TanhNormal and not dkw.get("tanh_loc", False)
              and bool((torch.as_tensor(dkw["low"]) == -1).all()) and bool((torch.as_tensor(dkw["high"]) == 1).all())
              and list(actor.in_keys) == ["observation"])
    except (AttributeError, IndexError, KeyError, TypeError):
        ok = False
    return SampledTanhNormalPolicy(actor) if ok else actor
