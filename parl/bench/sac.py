"""Section 4: SAC gradient steps per second, TorchRL loss (parl.agents.sac) against a plain-PyTorch
reference of the same algorithm on identical networks and batches.

`PlainSAC` mirrors make_sac + sac_update term by term: tanh-Gaussian actor (MLP -> loc and
softplus-biased scale, as NormalParamExtractor "biased_softplus_1.0"), twin Q MLPs on
cat(action, observation) with Polyak-averaged targets, clipped double-Q TD(0) target with the
entropy term, actor loss alpha * log pi - min Q (critic parameters frozen for that term),
temperature loss towards -dim(A), one backward of the summed losses, three Adam optimizers,
then the soft target update (fused Adam on both sides). `PlainSAC.from_torchrl` copies the TorchRL weights, so with the same
torch seed both draw the same noise and give the same losses (checked in tests/test_bench.py).
"""
from __future__ import annotations

import copy
import math

import torch
import torch.nn.functional as F
from tensordict import TensorDict
from torch import nn

from parl.bench.timing import Clock, Sample, interleave, rate, ratio, spread

OBS_DIM, ACT_DIM, HIDDEN, BATCH = 15, 3, (256, 256), 256
GAMMA, TAU, LR = 0.995, 0.005, 3e-4


def mlp(n_in: int, n_out: int, hidden=HIDDEN) -> nn.Sequential:
    layers, k = [], n_in
    for h in hidden:
        layers += [nn.Linear(k, h), nn.ReLU()]
        k = h
    layers.append(nn.Linear(k, n_out))
    return nn.Sequential(*layers)


class PlainSAC:
    def __init__(self, obs_dim=OBS_DIM, act_dim=ACT_DIM, hidden=HIDDEN, gamma=GAMMA, tau=TAU, lr=LR,
                 alpha_init: float = 1.0):
        self.gamma, self.tau = gamma, tau
        self.actor = mlp(obs_dim, 2 * act_dim, hidden)
        self.q = nn.ModuleList([mlp(obs_dim + act_dim, 1, hidden) for _ in range(2)])
        self.q_target = copy.deepcopy(self.q).requires_grad_(False)
        self.log_alpha = nn.Parameter(torch.tensor(math.log(alpha_init)))
        self.target_entropy = -float(act_dim)
        self.scale_bias = math.log(math.expm1(1.0 - 0.01))   # softplus(0 + b) + 0.01 = 1
        self.q_params = list(self.q.parameters())
        self.opt_actor = torch.optim.Adam(self.actor.parameters(), lr=lr, fused=True)   # as make_sac
        self.opt_q = torch.optim.Adam(self.q_params, lr=lr, fused=True)
        self.opt_alpha = torch.optim.Adam([self.log_alpha], lr=lr, fused=True)

    @classmethod
    def from_torchrl(cls, loss, **kw) -> "PlainSAC":
        """Same weights as a SACLoss built by parl.agents.sac.make_sac (same initial state)."""
        self = cls(**kw)
        with torch.no_grad():
            src = list(loss.actor_network_params.flatten_keys().values())
            for p, s in zip(self.actor.parameters(), src, strict=True):
                p.copy_(s)
            for mine, theirs in ((self.q, loss.qvalue_network_params), (self.q_target, loss.target_qvalue_network_params)):
                stacked = list(theirs.flatten_keys().values())
                for i, net in enumerate(mine):
                    for p, s in zip(net.parameters(), stacked, strict=True):
                        p.copy_(s[i])
            self.log_alpha.copy_(loss.log_alpha)
        return self

    def _sample(self, obs):
        loc, s = self.actor(obs).chunk(2, -1)
        scale = (F.softplus(s + self.scale_bias) + 0.01).clamp_min(1e-4)
        u = loc + scale * torch.randn_like(loc)
        a = torch.tanh(u)
        log_prob = (-((u - loc) ** 2) / (2 * scale ** 2) - scale.log() - 0.5 * math.log(2 * math.pi)).sum(-1)
        log_prob = log_prob - (2.0 * (math.log(2.0) - u - F.softplus(-2.0 * u))).sum(-1)
        return a, log_prob

    def losses(self, obs, act, rew, next_obs, terminated):
        alpha = self.log_alpha.detach().exp()
        with torch.no_grad():
            a2, lp2 = self._sample(next_obs)
            x2 = torch.cat([a2, next_obs], -1)
            v2 = torch.min(self.q_target[0](x2), self.q_target[1](x2)).squeeze(-1) - alpha * lp2
            target = rew + self.gamma * (~terminated).float() * v2
        x = torch.cat([act, obs], -1)
        loss_q = sum(F.mse_loss(q(x).squeeze(-1), target, reduction="none") for q in self.q).mean()
        a, lp = self._sample(obs)
        for p in self.q_params:              # the actor term must not move the critics
            p.requires_grad_(False)
        xa = torch.cat([a, obs], -1)
        min_q = torch.min(self.q[0](xa), self.q[1](xa)).squeeze(-1)
        for p in self.q_params:
            p.requires_grad_(True)
        loss_actor = (alpha * lp - min_q).mean()
        loss_alpha = (-self.log_alpha * (lp.detach() + self.target_entropy)).mean()
        return loss_actor, loss_q, loss_alpha, alpha

    def update(self, obs, act, rew, next_obs, terminated) -> dict[str, float]:
        loss_actor, loss_q, loss_alpha, alpha = self.losses(obs, act, rew, next_obs, terminated)
        for o in (self.opt_actor, self.opt_q, self.opt_alpha):
            o.zero_grad(set_to_none=True)
        (loss_actor + loss_q + loss_alpha).backward()
        for o in (self.opt_actor, self.opt_q, self.opt_alpha):
            o.step()
        with torch.no_grad():
            for t, p in zip(self.q_target.parameters(), self.q_params):
                t.lerp_(p, self.tau)
        return {"loss_actor": loss_actor.item(), "loss_qvalue": loss_q.item(), "alpha": alpha.item()}


def random_batches(n: int, batch=BATCH, obs_dim=OBS_DIM, act_dim=ACT_DIM, seed: int = 0) -> list[TensorDict]:
    """Replay-buffer-shaped batches (the keys the training loop stores), random contents."""
    g = torch.Generator().manual_seed(seed)
    out = []
    for _ in range(n):
        term = torch.rand(batch, 1, generator=g) < 0.02
        out.append(TensorDict({
            "observation": torch.randn(batch, obs_dim, generator=g),
            "action": torch.rand(batch, act_dim, generator=g) * 2 - 1,
            "next": {"observation": torch.randn(batch, obs_dim, generator=g),
                     "reward": torch.randn(batch, 1, generator=g),
                     "done": term.clone(), "terminated": term}}, batch_size=[batch]))
    return out


def plain_args(td: TensorDict):
    n = td["next"]
    return (td["observation"], td["action"], n["reward"].squeeze(-1), n["observation"], n["terminated"].squeeze(-1))


def build(seed: int = 0, hidden=HIDDEN):
    """(TorchRL loss, target updater, optimizer) exactly as training builds them, on the tcp_vel
    env's specs (observation 15, action 3), and a PlainSAC with the same weights."""
    from parl.agents.sac import make_actor_critic, make_sac
    from parl.envs.factory import make_env
    torch.manual_seed(seed)
    env = make_env(action="tcp_vel", seed=seed)
    obs_dim = env.observation_spec["observation"].shape[-1]
    act_dim = env.action_spec.shape[-1]
    if (obs_dim, act_dim) != (OBS_DIM, ACT_DIM):
        raise RuntimeError(f"bench: tcp_vel env has obs {obs_dim}, act {act_dim}; expected {OBS_DIM}, {ACT_DIM}")
    actor, qvalue = make_actor_critic(env, hidden)
    loss, upd, opt = make_sac(actor, qvalue, GAMMA, TAU, LR)
    plain = PlainSAC.from_torchrl(loss, hidden=hidden)
    return (loss, upd, opt), plain


def torchrl_block(sac, batches, n: int) -> Sample:
    from parl.agents.sac import sac_update
    loss, upd, opt = sac
    with Clock() as c:
        for i in range(n):
            sac_update(loss, upd, opt, batches[i % len(batches)])
    return c.sample(updates=n)


def plain_block(plain: PlainSAC, args, n: int) -> Sample:
    with Clock() as c:
        for i in range(n):
            plain.update(*args[i % len(args)])
    return c.sample(updates=n)


def run(quick: bool) -> tuple[dict, dict]:
    n = 10 if quick else 25
    rounds = 3 if quick else 15
    sac, plain = build()
    batches = random_batches(8)
    args = [plain_args(b) for b in batches]
    res = interleave({"torchrl": lambda: torchrl_block(sac, batches, n),
                      "plain": lambda: plain_block(plain, args, n)}, rounds)
    figs = {"sac.torchrl_updates_per_s": rate(res["torchrl"], "updates"),
            "sac.plain_updates_per_s": rate(res["plain"], "updates"),
            "sac.torchrl_updates_per_cpu_s": rate(res["torchrl"], "updates", "cpu"),
            "sac.plain_updates_per_cpu_s": rate(res["plain"], "updates", "cpu"),
            "sac.torchrl_over_plain": ratio(res["torchrl"], res["plain"], "updates"),
            "sac.torchrl_over_plain_cpu": ratio(res["torchrl"], res["plain"], "updates", "cpu")}
    ctx = {"block_updates": n, "rounds": rounds, "batch_size": BATCH, "hidden_sizes": list(HIDDEN),
           "obs_dim": OBS_DIM, "act_dim": ACT_DIM, "torch_num_threads": torch.get_num_threads(),
           "torchrl_over_plain_iqr": spread(res["torchrl"], res["plain"], "updates")}
    return figs, ctx


def update_rate_probe(seconds: float, sac=None, batches=None) -> tuple[Sample, tuple, list]:
    """sac_update for about `seconds` (reference rate bracketing the end-to-end runs)."""
    if sac is None:
        sac, _ = build()
        batches = random_batches(8)
    torchrl_block(sac, batches, 2)
    total = Sample(0.0, 0.0, {"updates": 0})
    while total.wall < seconds:
        s = torchrl_block(sac, batches, 10)
        total = Sample(total.wall + s.wall, total.cpu + s.cpu, {"updates": total.units["updates"] + 10})
    return total, sac, batches
