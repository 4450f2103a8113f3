"""Section 4: SAC gradient steps per second of the training update (parl.agents.sac.make_sac +
sac_update: FastSACLoss, algo=sac), TorchRL's stock SACLoss (algo=sac_torchrl) and the plain-
PyTorch reference (parl_bench/plain_sac.py, outside the package), fp32 and bf16 matmuls, at the
three network sizes of the comparison: tcp_vel / tcp_pose (observation 15, action 3), vices
(27, 9) and PA-RL (apf, 18, 14); batch 256, 2x256 ReLU, one thread; and both with LayerNorm
critics (algo.critic_layer_norm: the _ln cases). All cases of one size start
from the same weights and run interleaved in one `interleave` call (rotated order, per-round
ratios, medians).
"""
from __future__ import annotations

from pathlib import Path

import torch
from tensordict import TensorDict

from parl_bench.timing import Clock, Sample, interleave, rate, ratio, spread

HIDDEN, BATCH = (256, 256), 256
GAMMA, TAU, LR = 0.995, 0.005, 3e-4
SIZES = {"tcp_vel": (15, 3), "vices": (27, 9), "apf": (18, 14)}   # env -> (obs dim, action dim)
CASES = ("plain", "train", "torchrl", "plain_bf16", "train_bf16", "plain_ln", "train_ln")   # _ln: algo.critic_layer_norm
ORACLE = Path(__file__).resolve().parent / "plain_sac.py"


def load_oracle():
    """parl_bench/plain_sac.py, the plain-PyTorch reference (not installed with the package)."""
    from parl_bench import plain_sac
    return plain_sac


def random_batches(n: int, batch=BATCH, obs_dim=15, act_dim=3, seed: int = 0) -> list[TensorDict]:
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


def build(action: str = "tcp_vel", seed: int = 0, hidden=HIDDEN, loss: str = "fast", matmul_precision: str = "fp32",
          critic_layer_norm: bool = False):
    """(loss, target updater, optimizer) exactly as training builds them, on `action`'s env specs."""
    from parl.agents.sac import make_actor_critic, make_sac
    from parl.envs.factory import make_env
    torch.manual_seed(seed)
    env = make_env(action=action, seed=seed)
    dims = (env.observation_spec["observation"].shape[-1], env.action_spec.shape[-1])
    if action in SIZES and dims != SIZES[action]:
        raise RuntimeError(f"bench: {action} env has obs/act {dims}; expected {SIZES[action]}")
    actor, qvalue = make_actor_critic(env, hidden, critic_layer_norm=critic_layer_norm)
    return make_sac(actor, qvalue, GAMMA, TAU, LR, loss=loss, matmul_precision=matmul_precision)


def build_all(action: str, hidden=HIDDEN) -> dict:
    """Every case of one size, from the same initial weights."""
    oracle = load_oracle()
    train = build(action, hidden=hidden)
    sd = train[0].state_dict()
    out = {"train": train}
    for name, kw in (("torchrl", {"loss": "torchrl"}), ("train_bf16", {"matmul_precision": "bf16"})):
        out[name] = build(action, hidden=hidden, **kw)
        out[name][0].load_state_dict(sd)
    obs_dim, act_dim = SIZES[action]
    for name, prec in (("plain", "fp32"), ("plain_bf16", "bf16")):
        out[name] = oracle.PlainSAC(obs_dim, act_dim, hidden, GAMMA, TAU, LR, matmul_precision=prec).load_from_sacloss(train[0])
    out["train_ln"] = build(action, hidden=hidden, critic_layer_norm=True)
    out["plain_ln"] = oracle.PlainSAC(obs_dim, act_dim, hidden, GAMMA, TAU, LR,
                                      critic_layer_norm=True).load_from_sacloss(out["train_ln"][0])
    return out


def loss_block(sac, batches, n: int) -> Sample:
    from parl.agents.sac import sac_update
    loss, upd, opt = sac
    with Clock() as c:
        for i in range(n):
            sac_update(loss, upd, opt, batches[i % len(batches)])
    return c.sample(updates=n)


def plain_block(plain, args, n: int) -> Sample:
    with Clock() as c:
        for i in range(n):
            plain.update(*args[i % len(args)])
    return c.sample(updates=n)


def run(quick: bool) -> tuple[dict, dict]:
    n = 10 if quick else 25
    rounds = 3 if quick else 10
    # Emulated bf16 (no AVX-512 BF16 / AMX) runs ~25x slower per update: in quick mode its blocks are
    # 2 updates, so the quick bench checks its plumbing in seconds. Rates do not depend on n.
    from parl.agents.cpu_bf16 import has_native_bf16
    n_bf16 = 2 if quick and not has_native_bf16() else n
    oracle = load_oracle()
    figs, ctx = {}, {"block_updates": n, "bf16_block_updates": n_bf16, "rounds": rounds, "batch_size": BATCH,
                     "hidden_sizes": list(HIDDEN),
                     "sizes": {k: list(v) for k, v in SIZES.items()}, "torch_num_threads": torch.get_num_threads(),
                     "iqr": {}}
    worst = worst_ln = None
    for action, (obs_dim, act_dim) in SIZES.items():
        sacs = build_all(action)
        batches = random_batches(8, obs_dim=obs_dim, act_dim=act_dim)
        args = [oracle.plain_args(b) for b in batches]
        cases = {}
        for name in CASES:
            s, k = sacs[name], (n_bf16 if name.endswith("_bf16") else n)
            cases[name] = ((lambda s=s, k=k: plain_block(s, args, k)) if name.startswith("plain")
                           else (lambda s=s, k=k: loss_block(s, batches, k)))
        res = interleave(cases, rounds)
        p = f"sac.{action}."
        for name in CASES:
            figs[p + f"{name}_updates_per_s"] = rate(res[name], "updates")
            figs[p + f"{name}_updates_per_cpu_s"] = rate(res[name], "updates", "cpu")
        for num, den in (("train", "plain"), ("torchrl", "plain"), ("train", "torchrl"),
                         ("train_bf16", "plain_bf16"), ("train_bf16", "train"), ("train_ln", "plain_ln"),
                         ("train_ln", "train")):
            figs[p + f"{num}_over_{den}"] = ratio(res[num], res[den], "updates")
            ctx["iqr"][f"{action}.{num}_over_{den}"] = spread(res[num], res[den], "updates")
        figs[p + "train_over_plain_cpu"] = ratio(res["train"], res["plain"], "updates", "cpu")
        r = figs[p + "train_over_plain"]
        worst = r if worst is None else min(worst, r)
        r = figs[p + "train_ln_over_plain_ln"]
        worst_ln = r if worst_ln is None else min(worst_ln, r)
    figs["sac.train_over_plain_min"] = worst
    figs["sac.train_ln_over_plain_ln_min"] = worst_ln
    return figs, ctx


def update_rate_probe(seconds: float, sac=None, batches=None) -> tuple[Sample, tuple, list]:
    """The training update (sac_update) for about `seconds` at the tcp_vel size (reference rate
    bracketing the end-to-end runs)."""
    if sac is None:
        sac = build("tcp_vel")
        batches = random_batches(8)
    loss_block(sac, batches, 2)
    total = Sample(0.0, 0.0, {"updates": 0})
    while total.wall < seconds:
        s = loss_block(sac, batches, 10)
        total = Sample(total.wall + s.wall, total.cpu + s.cpu, {"updates": total.units["updates"] + 10})
    return total, sac, batches


