"""The plain-PyTorch SAC update: the bench's speed reference and a test oracle for parl's loss.

Not part of the installed package (pyproject installs parl* only): it is the yardstick the
training update (parl.agents.sac.make_sac + sac_update, FastSACLoss by default) is measured
against in `python -m parl_bench`, and tests/test_bench.py checks it computes the same losses and
gradients as TorchRL's SACLoss and as FastSACLoss from the same weights and noise.

Written as carefully as plain PyTorch allows on one CPU core: the twin critics as one batched
matmul (weights stacked [2, out, in], `baddbmm`), one actor forward for the current and one for
the next observations, no redundant critic forward, one fused Adam over all parameters (Adam is
per-parameter: the same maths as three Adams with one learning rate), the target update as one
`torch._foreach_lerp_`. `matmul_precision="bf16"` runs the network matmuls under bf16 autocast
(losses, Adam, master weights fp32). `critic_layer_norm=True` puts a LayerNorm after each hidden
layer of the critics (algo.critic_layer_norm), one native `layer_norm` per critic with its own
scale and shift.

The maths (SACLoss v2 as parl configures it): tanh-Gaussian actor (MLP -> loc, softplus-biased
scale as NormalParamExtractor "biased_softplus_1.0", scale_lb 1e-4), log-probability of the
pre-tanh sample minus the tanh log-Jacobian; target r + gamma (1 - terminated)
min_i (Q'_i(s', a') - alpha log pi(a'|s')); critic loss sum_i mean (Q_i(s, a) - target)^2; actor
loss mean(alpha log pi - min_i Q_i(s, pi(s))) with the critics frozen; temperature loss
mean(-log_alpha (log pi + target entropy)), target entropy -dim(A); then Polyak targets.
"""
from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

_HALF_LOG_2PI = 0.5 * math.log(2.0 * math.pi)
_LOG2 = math.log(2.0)


def _init_linear(n_in: int, n_out: int, lead: tuple = ()) -> tuple[nn.Parameter, nn.Parameter]:
    bound = 1.0 / math.sqrt(n_in)   # nn.Linear's default init
    w = torch.empty(*lead, n_out, n_in).uniform_(-bound, bound)
    b = torch.empty(*lead, n_out).uniform_(-bound, bound)
    return nn.Parameter(w), nn.Parameter(b)


class PlainSAC:
    def __init__(self, obs_dim: int, act_dim: int, hidden=(256, 256), gamma: float = 0.995, tau: float = 0.005,
                 lr: float = 3e-4, alpha_init: float = 1.0, matmul_precision: str = "fp32",
                 critic_layer_norm: bool = False):
        self.gamma, self.tau = gamma, tau
        self.bf16 = matmul_precision == "bf16"
        sizes_a = [obs_dim, *hidden, 2 * act_dim]
        sizes_q = [obs_dim + act_dim, *hidden, 1]
        self.actor = [_init_linear(i, o) for i, o in zip(sizes_a[:-1], sizes_a[1:])]
        # per critic layer: (weight, bias) or, with the LayerNorm after a hidden layer,
        # (weight, bias, LayerNorm scale, LayerNorm shift), all stacked over the two critics
        self.q = [_init_linear(i, o, (2,)) for i, o in zip(sizes_q[:-1], sizes_q[1:])]
        if critic_layer_norm:
            self.q = [(w, b, nn.Parameter(torch.ones(2, w.shape[1])), nn.Parameter(torch.zeros(2, w.shape[1])))
                      if i < len(self.q) - 1 else (w, b) for i, (w, b) in enumerate(self.q)]
        self.q_target = [tuple(p.detach().clone() for p in layer) for layer in self.q]
        self.log_alpha = nn.Parameter(torch.tensor(math.log(alpha_init)))
        self.target_entropy = -float(act_dim)
        self.scale_bias = math.log(math.expm1(1.0 - 0.01))   # softplus(0 + b) + 0.01 = 1
        self.params = [p for wb in self.actor + self.q for p in wb] + [self.log_alpha]
        self.q_flat = [p for layer in self.q for p in layer]
        self.q_target_flat = [p for layer in self.q_target for p in layer]
        self.opt = torch.optim.Adam(self.params, lr=lr, fused=True)

    def load_from_sacloss(self, loss) -> "PlainSAC":
        """Copy the weights of a SACLoss / FastSACLoss built by parl.agents.sac.make_sac."""
        with torch.no_grad():
            srcs = (list(loss.actor_network_params.flatten_keys().values()),
                    list(loss.qvalue_network_params.flatten_keys().values()),
                    list(loss.target_qvalue_network_params.flatten_keys().values()))
            dsts = ([p for wb in self.actor for p in wb], self.q_flat, self.q_target_flat)
            for src, dst in zip(srcs, dsts):
                for d, s in zip(dst, src, strict=True):
                    d.copy_(s)
            self.log_alpha.copy_(loss.log_alpha)
        return self

    def _autocast(self):
        return torch.autocast(device_type="cpu", dtype=torch.bfloat16, enabled=self.bf16)

    def _sample(self, obs):
        x = obs
        with self._autocast():
            for i, (w, b) in enumerate(self.actor):
                x = F.linear(x, w, b)
                if i < len(self.actor) - 1:
                    x = x.relu()
        loc, s = x.float().chunk(2, -1)
        scale = (F.softplus(s + self.scale_bias) + 0.01).clamp_min(1e-4)
        eps = torch.randn_like(loc)
        u = loc + scale * eps
        log_prob = (-0.5 * eps.square() - scale.log() - _HALF_LOG_2PI).sum(-1)
        log_prob = log_prob - (2.0 * (_LOG2 - u - F.softplus(-2.0 * u))).sum(-1)
        return u.tanh(), log_prob

    def _q(self, action, obs, layers):
        x = torch.cat([action, obs], -1).expand(2, -1, -1)
        with self._autocast():
            for i, (w, b, *ln) in enumerate(layers):
                x = torch.baddbmm(b.unsqueeze(1), x, w.transpose(1, 2))
                if ln:
                    x = torch.stack([F.layer_norm(xi, xi.shape[-1:], g, c)
                                     for xi, g, c in zip(x.unbind(0), ln[0].unbind(0), ln[1].unbind(0))])
                if i < len(layers) - 1:
                    x = x.relu()
        return x.float().squeeze(-1)

    def losses(self, obs, act, rew, next_obs, terminated):
        alpha = self.log_alpha.detach().exp()
        with torch.no_grad():
            a2, lp2 = self._sample(next_obs)
            v2 = (self._q(a2, next_obs, self.q_target) - alpha * lp2).min(0)[0]
            target = rew + self.gamma * (~terminated).float() * v2
        loss_q = (self._q(act, obs, self.q) - target).square().sum(0).mean()
        a, lp = self._sample(obs)
        frozen = [tuple(p.detach() for p in layer) for layer in self.q]   # the actor term must not move the critics
        loss_actor = (alpha * lp - self._q(a, obs, frozen).min(0)[0]).mean()
        loss_alpha = (-self.log_alpha * (lp.detach() + self.target_entropy)).mean()
        return loss_actor, loss_q, loss_alpha, alpha

    def update(self, obs, act, rew, next_obs, terminated) -> dict[str, torch.Tensor]:
        loss_actor, loss_q, loss_alpha, alpha = self.losses(obs, act, rew, next_obs, terminated)
        self.opt.zero_grad(set_to_none=True)
        (loss_actor + loss_q + loss_alpha).backward()
        self.opt.step()
        with torch.no_grad():
            torch._foreach_lerp_(self.q_target_flat, self.q_flat, self.tau)
        return {"loss_actor": loss_actor.detach(), "loss_qvalue": loss_q.detach(), "alpha": alpha}


def plain_args(td):
    """(obs, act, reward, next_obs, terminated) of a replay-buffer batch."""
    n = td["next"]
    return (td["observation"], td["action"], n["reward"].squeeze(-1), n["observation"], n["terminated"].squeeze(-1))
