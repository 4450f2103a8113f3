"""Does a motion-command policy (tcp_vel, tcp_pose, vices) fail because it cannot insert, or because
its task pays more for not inserting? docs/design.md, "Success value".

  python scripts/success_incentive.py RUN_DIR [--checkpoint last|best|PATH] [--switch 0.5]

For each of the 27 grid episodes the policy's own rollout is run; where it does not succeed, the
same episode (same seed, so identical up to then) is run again with the z component of the motion
command forced to full downward from decision `switch x length` on. Printed per episode and in sum:
whether each rollout succeeds, the discounted return the learner would see from that decision under
both readings of success (algo.success_value: terminal = value 0 after success, absorbing = the
final state's dense reward forever; a timeout is bootstrapped as the last reward held forever,
the stationary value the critic is trained towards), and the critic's min(Q1, Q2) of the policy's
action and of the forced one at that decision.
"""
from __future__ import annotations

import argparse
import sys

import numpy as np
import torch

from parl.rollout.grid import grid_episodes
from parl.replay.critic import min_twin_q
from parl.replay.probe import probe_rollout
from parl.training.checkpoint import load_run_policy
from parl.training.success_value import learner_reward

MOTION_INTERFACES = ("tcp_vel", "tcp_pose", "vices")


def rollout(rp, seed: int, offset_mm, switch_at: int | None):
    """Rewards, terminated flag, and (at switch_at) the observation and both actions."""
    at = []

    def force_down(k, o, a):
        if switch_at is None or k < switch_at:
            return None
        forced = a.clone()
        forced[..., 2] = -1.0          # normalized action: z motion fully down
        if k == switch_at:
            at.append((o, a, forced))
        return forced

    rewards, terminated = probe_rollout(rp, seed, offset_mm, force_down)
    return rewards, terminated, (at[0] if at else None)


def learner_return(rewards, terminated: bool, k: int, gamma: float, bonus: float, mode: str) -> float:
    r = torch.tensor(rewards[k:], dtype=torch.float64)[:, None]
    term = torch.zeros_like(r, dtype=torch.bool)
    term[-1] = terminated
    r = learner_reward(r, term, gamma, bonus, mode)[:, 0].numpy()
    g = float(np.sum(r * gamma ** np.arange(len(r))))
    if not terminated:   # truncated: bootstrapped; the stationary value of the last state
        g += gamma ** len(r) * rewards[-1] / (1.0 - gamma)
    return g


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run_dir")
    ap.add_argument("--checkpoint", default="last", help="last | best | a .pt path (default last)")
    ap.add_argument("--switch", type=float, default=0.5,
                    help="fraction of the policy's failed episode after which z is forced down (default 0.5)")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    rp = load_run_policy(args.run_dir, args.checkpoint)
    name = str(rp.cfg.action.name)
    if name not in MOTION_INTERFACES:
        print(f"success_incentive: action.name={name!r}: this check forces the z motion command, "
              f"allowed: {', '.join(MOTION_INTERFACES)}", file=sys.stderr)
        return 2
    if not (0.0 <= args.switch < 1.0):
        print(f"success_incentive: --switch={args.switch}: allowed range [0, 1)", file=sys.stderr)
        return 2
    gamma, bonus, e = float(rp.cfg.algo.gamma), float(rp.cfg.env.task.success_bonus), rp.cfg.eval
    print(f"{args.run_dir} ({rp.path.name}, gamma {gamma}, learner trained with success_value="
          f"{rp.cfg.algo.get('success_value', 'terminal')})\n")
    print("| episode | hole mm | policy | forced down | return from switch, policy: terminal / absorbing | "
          "forced: terminal / absorbing | Q(policy) | Q(forced) |")
    print("|---|---|---|---|---|---|---|---|")
    counts = {"episodes": 0, "policy_success": 0, "forced_success": 0, "terminal_prefers_failing": 0,
              "absorbing_prefers_failing": 0, "critic_prefers_policy": 0}
    for k_ep, (seed, (gx, gy), _) in enumerate(grid_episodes(list(e.grid_mm), e.trials, e.seed)):
        r, term, _ = rollout(rp, seed, (gx, gy), None)
        counts["episodes"] += 1
        if term:
            counts["policy_success"] += 1
            print(f"| {k_ep} | {gx:+.0f}, {gy:+.0f} | success | - | - | - | - | - |")
            continue
        k = int(args.switch * len(r))
        rf, term_f, (o, a, forced) = rollout(rp, seed, (gx, gy), k)
        g = {m: (learner_return(r, term, k, gamma, bonus, m), learner_return(rf, term_f, k, gamma, bonus, m))
             for m in ("terminal", "absorbing")}
        q_pi = float(min_twin_q(rp.learner.loss, o[None], a[None]))
        q_f = float(min_twin_q(rp.learner.loss, o[None], forced[None]))
        if term_f:
            counts["forced_success"] += 1
            counts["terminal_prefers_failing"] += g["terminal"][0] > g["terminal"][1]
            counts["absorbing_prefers_failing"] += g["absorbing"][0] > g["absorbing"][1]
            counts["critic_prefers_policy"] += q_pi > q_f
        print(f"| {k_ep} | {gx:+.0f}, {gy:+.0f} | fail | {'success' if term_f else 'fail'} | "
              f"{g['terminal'][0]:,.0f} / {g['absorbing'][0]:,.0f} | {g['terminal'][1]:,.0f} / "
              f"{g['absorbing'][1]:,.0f} | {q_pi:,.0f} | {q_f:,.0f} |")
    c = counts
    print(f"\n{c['policy_success']}/{c['episodes']} policy successes; of the {c['episodes'] - c['policy_success']} "
          f"failures, forcing z down succeeds in {c['forced_success']}. Among those, the policy's failing "
          f"rollout pays more under terminal in {c['terminal_prefers_failing']}, under absorbing in "
          f"{c['absorbing_prefers_failing']}; the critic ranks the policy's action above the succeeding one "
          f"in {c['critic_prefers_policy']}.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
