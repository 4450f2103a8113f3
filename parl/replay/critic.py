"""`python -m parl.replay.critic RUN_OR_SWEEP_DIR ... [--returns]`: is each run's critic still an
estimate of a return the task can pay?

SAC's critics can drift upward until they no longer estimate anything (docs/design.md, "Critic
divergence"); the losses then grow without the learning curve saying why. Two checks:

* **bound** (cheap, from the run dir: parl.report.critic_bound): q_policy against the largest
  soft return any policy can collect, Q_max(alpha).
* **returns** (`--returns`, needs checkpoint.pt; builds the run's learner): min(Q1, Q2) on the
  newest replay transitions against the discounted return actually collected after each (same
  gamma, rewards only: the soft return adds the entropy bonus, negative at SAC's target entropy,
  so an honest critic sits at or below it). The rewards are the replay buffer's, i.e. the
  learner's: with algo.success_value=absorbing a success's reward carries the absorbing state's
  value (parl.training.success_value), which the bound above already covers (that state pays at
  most r_max per decision). Only transitions whose return is known count: their
  episode terminated, or they lie >= horizon decisions before its truncation (gamma^horizon < 2 %).

Exit status 1 if a run's critic is above its bound, 2 on bad input.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from parl import code_trust
from parl.replay.buffer import ReplayColumns
from parl.report.critic_bound import bound_check
from parl.report.load import ReportError, find_run_dirs


def discounted_returns(reward: np.ndarray, done: np.ndarray, terminated: np.ndarray, gamma: float):
    """Per transition (in time order): the discounted return of the rewards from it to its
    episode's end, how many decisions that is, and whether the episode terminated (else it was
    truncated, or is still running at the buffer's end)."""
    n = len(reward)
    G, remaining, term = np.zeros(n), np.zeros(n, dtype=np.int64), np.zeros(n, dtype=bool)
    acc, k, ended = 0.0, 0, False
    for i in range(n - 1, -1, -1):
        if done[i]:
            acc, k, ended = 0.0, 0, bool(terminated[i])
        acc = reward[i] + gamma * acc
        k += 1
        G[i], remaining[i], term[i] = acc, k, ended
    return G, remaining, term


def min_twin_q(loss, obs, act):
    """min(Q1, Q2)(s, a) of a SACLoss's critics (each of the stacked parameter sets put into its
    critic module in turn: the stock module's own forward, whichever loss class trained it)."""
    import torch
    from tensordict import TensorDict
    with torch.no_grad():
        qs = []
        for params in loss.qvalue_network_params.unbind(0):
            with params.to_module(loss.qvalue_network):
                td = TensorDict({"observation": obs, "action": act}, batch_size=[len(obs)])
                qs.append(loss.qvalue_network(td)["state_action_value"].reshape(-1))
    return torch.minimum(*qs)


def returns_check(run_dir: Path, newest: int = 20000, horizon: int | None = None) -> dict:
    """min(Q1, Q2) against the collected discounted return on the newest replay transitions whose
    return is known (checkpoint.pt: learner and replay buffer). horizon: decisions before a
    truncation from which a return counts as known (default: gamma^horizon = 2 %)."""
    from parl.training.checkpoint import load_run_policy
    rp = load_run_policy(run_dir, "last")
    loss, ck = rp.learner.loss, rp.ck
    gamma = float(rp.cfg.algo.gamma)
    try:
        col = ReplayColumns(ck)
    except ValueError as e:
        raise ReportError(f"{run_dir}: {e}") from None
    reward, done, term = col.flag("next.reward"), col.flag("next.done"), col.flag("next.terminated")
    G, remaining, terminated = discounted_returns(reward, done, term, gamma)
    if horizon is None:
        horizon = int(math.ceil(math.log(0.02) / math.log(gamma))) if gamma > 0 else 1
    known = np.nonzero(terminated | (remaining >= horizon))[0][-newest:]
    if len(known) == 0:
        raise ReportError(f"{run_dir}: no replay transition with a known return (horizon {horizon} decisions)")
    q = min_twin_q(loss, col("observation")[known], col("action")[known]).numpy()
    ret = G[known]
    return {"transitions": len(known), "q_mean": float(q.mean()), "return_mean": float(ret.mean()),
            "ratio": float(q.mean() / ret.mean()) if ret.mean() != 0 else math.nan,
            "alpha": float(loss.log_alpha.detach().exp()), "horizon": horizon}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m parl.replay.critic", description=__doc__.split("\n\n")[0])
    ap.add_argument("paths", nargs="+", type=Path, help="run dirs or sweep dirs")
    ap.add_argument("--returns", action="store_true",
                    help="also compare the critics with the collected returns on the newest replay data (checkpoint.pt)")
    ap.add_argument("--newest", type=int, default=20000, help="replay transitions for --returns (default 20000)")
    code_trust.add_argument(ap)
    args = ap.parse_args(argv)
    code_trust.apply_arguments(args)
    try:
        dirs = find_run_dirs(args.paths)
    except ReportError as e:
        print(f"parl.replay.critic: {e}", file=sys.stderr)
        return 2
    head = "| run | q_policy (last tenth) | bound | alpha | first above bound (physics step) | share above | source |"
    print(head + (" Q on replay | collected return | Q / return |" if args.returns else ""))
    print("|---" * (head.count("|") - 1 + (3 if args.returns else 0)) + "|")
    bad = 0
    for d in dirs:
        b = bound_check(d)
        if b is None:
            print(f"| {d.name} | - | - | - | - | - | no learner statistics |" + (" - | - | - |" if args.returns else ""))
            continue
        bad += b.diverged
        first = f"{b.first_above:,.0f}" if b.first_above is not None else "never"
        line = (f"| {d.name} | {b.q_last:,.0f} | {b.bound_last:,.0f} | {b.alpha_last:.3f} | {first} | "
                f"{100 * b.above_share:.0f} % | {b.source} |")
        if args.returns:
            if (d / "checkpoint.pt").is_file():
                try:
                    r = returns_check(d, args.newest)
                    line += f" {r['q_mean']:,.0f} | {r['return_mean']:,.0f} | {r['ratio']:.2f} |"
                except ReportError as e:
                    line += f" - | - | {e} |"
            else:
                line += " - | - | no checkpoint.pt |"
        print(line)
    print(f"{len(dirs)} runs, {bad} with the critic above its bound (diverged)")
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
