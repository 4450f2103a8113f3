"""`FastSACLoss`: TorchRL's `SACLoss` with its forward written as plain tensor maths.

It *is* a `SACLoss` (subclass): the same constructor, parameters (`actor_network_params`, the
twin critics stacked as `qvalue_network_params` [2, ...], `target_qvalue_network_params`,
`log_alpha`), state_dict keys, value estimator (`make_value_estimator`, TD(0) with its `gamma`
buffer), `SoftUpdate` and `group_optimizers` compatibility, in-keys and out-keys
(loss_actor, loss_qvalue, loss_alpha, alpha, entropy), so checkpoints load into either class.
Only `forward` differs. TorchRL's forward swaps functional parameters into the modules, builds and
fills TensorDicts, runs the critics under vmap and makes two TanhNormal objects per update: ~30 %
of an update on one CPU core at the paper's sizes. This forward reads the same parameters
directly and computes the same losses:

- the actor MLP with `F.linear`, loc / scale as NormalParamExtractor("biased_softplus_1.0"),
  the reparametrized sample and its log-probability as `TanhNormal.rsample_and_log_prob` scores
  it (Normal log-density of the pre-tanh value minus the tanh log-Jacobian), squashed with
  `torch.tanh` where SACLoss uses torchrl's `safetanh_noeps` (`_safe_tanh`: they differ only where
  |u| > 7.25, by < 1e-6; without grad the same clamp is applied);
- both critics as one batched matmul (`baddbmm` on the [2, ...] stacked weights), three times:
  target critics on (a', s') without grad, critics on (a, s) for the TD loss, detached critics
  on (pi(s), s) for the actor loss;
- the SACLoss v2 target r + gamma (1 - terminated) min_i (Q'_i - alpha log pi'), the sum over
  critics of the squared TD errors averaged over the batch, alpha log pi - min Q, and
  -log_alpha (log pi + target entropy).

Not written: SACLoss's per-sample priority (td_error) into the input batch, which only a
prioritized replay buffer reads (parl's is uniform).

The random draws happen in SACLoss's order (next-state action first, then the current one), so
with the same torch seed both classes give the same losses and gradients
(tests/test_fast_sac.py). `matmul_precision="bf16"` runs the network matmuls under
`torch.autocast(bfloat16)` only; the losses, optimizer state and master weights stay float32.

Supported: what parl.agents.sac builds (MLPs with ReLU, Tanh or ELU hidden layers, optionally a
LayerNorm after each hidden Linear of the critic, TanhNormal on [-1, 1] without tanh_loc,
loss_function "l2", reduction "mean", no alpha bounds, no skip_done_states, a TD(0) value
estimator). Anything else raises at construction or at the first forward; use algo=sac_torchrl.
"""
from __future__ import annotations

import contextlib
import math

import torch
import torch.nn.functional as F
from tensordict import TensorDict, TensorDictBase
from torch import nn

from parl.agents.sac_config import MATMUL_PRECISIONS
from torchrl.objectives import SACLoss, SoftUpdate
from torchrl.objectives.value import TD0Estimator

_HALF_LOG_2PI = 0.5 * math.log(2.0 * math.pi)
_LOG2 = math.log(2.0)
_TANH_LIM = 1.0 - torch.finfo(torch.float32).resolution   # torchrl's safetanh_noeps clamp


def _safe_tanh(u: torch.Tensor) -> torch.Tensor:
    """torch.tanh in place of torchrl's `safetanh_noeps` (tanh clamped to +-(1 - 1e-6), an
    autograd.Function that costs ~3x a native tanh forward and backward here). They differ only
    where |u| > 7.25, where tanh(u) is within 1e-6 of +-1 already: the action by < 1e-6, the
    gradient 1 - tanh^2 by < 2e-6. Without grad the clamp is kept (in place, free)."""
    y = torch.tanh(u)
    if not u.requires_grad:
        return y.clamp_(-_TANH_LIM, _TANH_LIM)
    return y


# The hidden activations of parl.agents.sac.ACTIVATIONS as plain functions (ELU with its default alpha).
_ACTIVATIONS = {nn.ReLU: torch.relu, nn.Tanh: torch.tanh, nn.ELU: F.elu}


def _linear_keys(params: TensorDictBase, mlp: nn.Module, prefix: tuple[str, ...]):
    """([(weight key, bias key, LayerNorm keys or None), ...] of the Linear layers of `mlp`, found
    in `params` under `prefix`; the hidden activation as a function). `mlp` is an nn.Sequential of
    Linear layers, one activation type of _ACTIVATIONS and, optionally, a LayerNorm right after a
    Linear (algo.critic_layer_norm); any other layer is refused. LayerNorm keys: (weight key, bias
    key, eps)."""
    keys, acts = [], set()
    for name, m in mlp.named_children():
        if isinstance(m, nn.Linear):
            keys.append([(*prefix, name, "weight"), (*prefix, name, "bias"), None])
        elif isinstance(m, nn.LayerNorm) and keys and keys[-1][2] is None and m.elementwise_affine \
                and m.bias is not None and len(m.normalized_shape) == 1:
            keys[-1][2] = ((*prefix, name, "weight"), (*prefix, name, "bias"), float(m.eps))
        elif type(m) in _ACTIVATIONS and not (isinstance(m, nn.ELU) and m.alpha != 1.0):
            acts.add(type(m))
        else:
            raise ValueError(f"FastSACLoss: MLP layer {name} is {m}; only Linear, LayerNorm (affine, after a "
                             f"Linear) and {', '.join(c.__name__ for c in _ACTIVATIONS)} (ELU alpha=1) are supported")
    if len(acts) > 1:
        raise ValueError(f"FastSACLoss: one activation type per MLP, got {sorted(c.__name__ for c in acts)}")
    have = set(params.keys(True, True))
    for wk, bk, ln in keys:
        for k in (wk, bk) + ((ln[0], ln[1]) if ln else ()):
            if k not in have:
                raise ValueError(f"FastSACLoss: parameter {k} not found")
    return [tuple(k) for k in keys], _ACTIVATIONS[acts.pop()] if acts else torch.relu


class FastSACLoss(SACLoss):
    """SACLoss with a fused plain-tensor forward (see the module docstring)."""

    def __init__(self, actor_network, qvalue_network, *, matmul_precision: str = "fp32", **kwargs):
        super().__init__(actor_network, qvalue_network, **kwargs)
        if matmul_precision not in MATMUL_PRECISIONS:
            raise ValueError(f"matmul_precision={matmul_precision!r}: allowed {MATMUL_PRECISIONS}")
        self.matmul_precision = matmul_precision
        if self._version != 2 or self.num_qvalue_nets != 2:
            raise ValueError("FastSACLoss: SAC v2 (no value network) with 2 critics only")
        if self.loss_function != "l2" or self.reduction != "mean" or self.skip_done_states:
            raise ValueError("FastSACLoss: loss_function='l2', reduction='mean', skip_done_states=False only")
        if self.min_log_alpha is not None or self.max_log_alpha is not None:
            raise ValueError("FastSACLoss: alpha bounds are not supported")
        if self.delay_actor:
            raise ValueError("FastSACLoss: delay_actor=False only")
        # Actor: ProbabilisticActor(TensorOutputModule(Sequential(MLP, NormalParamExtractor)), TanhNormal)
        try:
            seq = actor_network.module[0].module
            mlp, extractor = seq[0], seq[1]
            mapping = extractor.scale_mapping
            self._scale_bias = float(mapping.bias)
            self._scale_min = float(mapping.min_val)
            self._scale_lb = float(extractor.scale_lb)
        except (AttributeError, IndexError, TypeError) as e:
            raise ValueError(f"FastSACLoss: unsupported actor layout ({e}); build it with parl.agents.sac") from None
        dkw = actor_network.module[1].distribution_kwargs
        low, high = torch.as_tensor(dkw.get("low", -1.0)), torch.as_tensor(dkw.get("high", 1.0))
        if dkw.get("tanh_loc", False) or not (bool((low == -1).all()) and bool((high == 1).all())):
            raise ValueError("FastSACLoss: TanhNormal on [-1, 1] without tanh_loc only")
        self._actor_keys, self._actor_act = _linear_keys(self.actor_network_params, mlp, ("module", "0", "module", "0"))
        self._q_keys, self._q_act = _linear_keys(self.qvalue_network_params, qvalue_network.module, ("module",))
        if list(qvalue_network.in_keys) != ["action", "observation"] or list(actor_network.in_keys) != ["observation"]:
            raise ValueError("FastSACLoss: critic in_keys ['action', 'observation'], actor in_keys ['observation'] only")

    # -- parameters -----------------------------------------------------------------------
    # The parameter tensors are looked up once and cached: TensorDict lookups cost ~1 % of an
    # update. They are the objects the optimizer holds, so they are as stable as training needs;
    # load_state_dict copies into them, and the cache is dropped on load_state_dict and _apply.
    def _param_lists(self):
        c = self.__dict__.get("_parl_param_cache")
        if c is None:
            def get(td, keys):   # per Linear: (weight, bias, LayerNorm (weight, bias, eps) or None)
                return [(td.get(w), td.get(b), ln and (td.get(ln[0]), td.get(ln[1]), ln[2])) for w, b, ln in keys]
            c = self.__dict__["_parl_param_cache"] = (
                get(self.actor_network_params, self._actor_keys),
                get(self.qvalue_network_params, self._q_keys),
                get(self.target_qvalue_network_params, self._q_keys))
        return c

    def _drop_param_cache(self):
        self.__dict__.pop("_parl_param_cache", None)

    def load_state_dict(self, *args, **kwargs):
        out = super().load_state_dict(*args, **kwargs)
        self._drop_param_cache()
        return out

    def _apply(self, *args, **kwargs):
        self._drop_param_cache()
        return super()._apply(*args, **kwargs)

    # -- networks -------------------------------------------------------------------------
    def _autocast(self, device: torch.device):
        if self.matmul_precision == "fp32":
            return contextlib.nullcontext()
        return torch.autocast(device_type=device.type, dtype=torch.bfloat16)

    def _policy(self, obs: torch.Tensor, layers) -> tuple[torch.Tensor, torch.Tensor]:
        """Reparametrized tanh-Gaussian sample and its log-probability (TanhNormal's
        rsample_and_log_prob)."""
        x = obs
        with self._autocast(obs.device):
            for i, (w, b, ln) in enumerate(layers):
                x = F.linear(x, w, b)
                if ln is not None:
                    x = F.layer_norm(x, x.shape[-1:], ln[0], ln[1], ln[2])
                if i < len(layers) - 1:
                    x = self._actor_act(x)
        loc, s = x.float().chunk(2, -1)
        scale = (F.softplus(s + self._scale_bias) + self._scale_min).clamp_min(self._scale_lb)
        eps = torch.randn_like(loc)
        u = loc + scale * eps
        log_prob = (-0.5 * eps.square() - scale.log() - _HALF_LOG_2PI).sum(-1)
        log_prob = log_prob - (2.0 * (_LOG2 - u - F.softplus(-2.0 * u))).sum(-1)
        return _safe_tanh(u), log_prob

    def _critics(self, action: torch.Tensor, obs: torch.Tensor, layers) -> torch.Tensor:
        """Both critics on cat(action, obs) as batched matmuls: [2, B]."""
        x = torch.cat([action, obs], -1)
        x = x.unsqueeze(0).expand(len(layers[0][0]), *x.shape)
        with self._autocast(obs.device):
            for i, (w, b, ln) in enumerate(layers):
                x = torch.baddbmm(b.unsqueeze(-2), x, w.transpose(-1, -2))
                # one native layer_norm per critic with its own affine: what each stock critic's
                # nn.LayerNorm computes, and ~5 % faster per update than normalising both at once
                # and applying the stacked scale and shift with addcmul (docs/performance.md)
                if ln is not None:
                    x = torch.stack([F.layer_norm(xi, xi.shape[-1:], g, c, ln[2])
                                     for xi, g, c in zip(x.unbind(0), ln[0].unbind(0), ln[1].unbind(0))])
                if i < len(layers) - 1:
                    x = self._q_act(x)
        return x.float().squeeze(-1)

    # -- loss -----------------------------------------------------------------------------
    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        est = self.value_estimator
        if type(est) is not TD0Estimator:
            raise ValueError(f"FastSACLoss: TD(0) value estimator only, got {type(est).__name__}")
        k = self.tensor_keys
        obs = tensordict.get("observation")
        act = tensordict.get(k.action)
        nxt = tensordict.get("next")
        next_obs = nxt.get("observation")
        reward = nxt.get(k.reward).squeeze(-1)
        terminated = nxt.get(k.terminated).squeeze(-1)
        actor_p, q_p, q_target_p = self._param_lists()
        log_alpha = self.log_alpha
        alpha = log_alpha.detach().exp()

        with torch.no_grad():
            a2, lp2 = self._policy(next_obs, actor_p)
            q2 = self._critics(a2, next_obs, q_target_p)
            v2 = (q2 - alpha * lp2).min(0)[0]
            target = reward + est.gamma * (~terminated).int() * v2

        q = self._critics(act, obs, q_p)
        loss_qvalue = (q - target).square().sum(0).mean()

        a, lp = self._policy(obs, actor_p)
        qa = self._critics(a, obs, [(w.detach(), b.detach(), ln and (ln[0].detach(), ln[1].detach(), ln[2]))
                                    for w, b, ln in q_p])
        loss_actor = (alpha * lp - qa.min(0)[0]).mean()
        lp = lp.detach()
        loss_alpha = (-log_alpha * (lp + self.target_entropy)).mean()
        return TensorDict._new_unsafe({"loss_actor": loss_actor, "loss_qvalue": loss_qvalue,
                                       "loss_alpha": loss_alpha, "alpha": alpha, "entropy": -lp.mean()},
                                      batch_size=torch.Size([]))


class FusedSoftUpdate(SoftUpdate):
    """SoftUpdate (same construction, eps / tau, state_dict, the loss's target parameters) whose
    step is one `torch._foreach_lerp_` over every (target, source) pair instead of a Python loop
    of TensorDict lookups and one lerp_ each (~2 % of an update). The pairs are gathered once, on
    the first step after init_ (the parameter tensors are the ones the optimizer holds)."""

    def step(self) -> None:
        if not self.initialized:
            raise Exception(f"{type(self).__name__} must be initialized (`init_()`) before calling step()")
        pairs = self.__dict__.get("_parl_pairs")
        if pairs is None:
            src, tgt = [], []
            for key, param in self._sources.items(True, True):
                key = key if isinstance(key, tuple) else (key,)
                target = self._targets.get(("target_" + key[0], *key[1:]))
                if target.requires_grad:
                    raise RuntimeError("the target parameter is part of a graph.")
                src.append(param.data)
                tgt.append(target.data)
            pairs = self.__dict__["_parl_pairs"] = (tgt, src)
        torch._foreach_lerp_(pairs[0], pairs[1], 1 - self.eps)

    def init_(self) -> None:
        self.__dict__.pop("_parl_pairs", None)
        super().init_()
