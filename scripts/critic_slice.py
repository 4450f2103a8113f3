"""Where does a trained policy stop, and what does its critic say about moving from there?

  python scripts/critic_slice.py RUN_DIR [--checkpoint last|best|PATH] [--episodes 13]
                                 [--at 50,150,300,600] [--points 9]

Replays evaluation grid episodes (same seeds and hole offsets as the evaluation) with the policy's
deterministic actions. At each decision in --at it prints the peg tip relative to the goal, the
reward there and the value of holding that state forever (r / (1 - gamma), what a critic of a
policy that stays should approach), the critic's min(Q1, Q2) at the policy's action, and Q along
each action axis over [-1, 1] with the other components at the policy's.

How to read it: SAC's actor climbs its critic, so a converged actor sits at a local maximum of
every slice; that alone says nothing. A slice that rises away from the policy's action means the
critic knows a better action and the actor lags it. A slice with its only peak at the policy's
action, in a state short of the goal, means the critic sees no single-decision change that pays
more: the policy is at a local optimum of actor and critic together, which only a change
sustained over many decisions (or exploration) could leave. Far from the policy's action the
replay buffer holds few actions of that state, so how steeply Q falls towards +-1 is the
network's extrapolation, not a measured cost.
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


def _int_list(text: str) -> list[int] | None:
    """Comma-separated integers >= 0, or None if `text` is not that."""
    try:
        vals = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        return None
    return vals if vals and min(vals) >= 0 else None


def slice_episode(rp, seed: int, offset_mm, at: set[int], points: int) -> list[dict]:
    """One row per (decision in `at`, action axis): state, Q(policy) and Q along that axis."""
    sim, gamma = rp.env.base_env.sim, float(rp.cfg.algo.gamma)
    loss, grid = rp.learner.loss, torch.linspace(-1.0, 1.0, points)
    rows = []

    def inspect(k, o, a):
        if k not in at:
            return None
        rel_mm = (sim.tip_pos - sim.goal) * 1000.0
        r = float(sim.reward())
        q_pi = float(min_twin_q(loss, o[None], a[None]))
        for axis in range(a.shape[-1]):
            b = a.repeat(points, 1)
            b[:, axis] = grid
            q = min_twin_q(loss, o.expand(points, -1), b).numpy()
            rows.append({"decision": k, "tip_minus_goal_mm": rel_mm, "reward": r, "hold_value": r / (1.0 - gamma),
                         "axis": axis, "policy_action": float(a[axis]), "q_policy": q_pi, "q_slice": q})
        return None

    probe_rollout(rp, seed, offset_mm, inspect)
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run_dir")
    ap.add_argument("--checkpoint", default="last", help="last | best | a .pt path (default last)")
    ap.add_argument("--episodes", default="13", help="grid episode indices, comma-separated (default 13: hole at 0, 0)")
    ap.add_argument("--at", default="50,150,300,600", help="decisions to inspect, comma-separated")
    ap.add_argument("--points", type=int, default=9, help="points of each axis slice over [-1, 1] (default 9)")
    args = ap.parse_args(argv)
    if args.points < 2:
        print(f"critic_slice: --points={args.points}: allowed: an integer >= 2", file=sys.stderr)
        return 2
    episodes, at = _int_list(args.episodes), _int_list(args.at)
    for name, text, vals in (("--episodes", args.episodes, episodes), ("--at", args.at, at)):
        if vals is None:
            print(f"critic_slice: {name}={text!r}: allowed: comma-separated integers >= 0", file=sys.stderr)
            return 2
    at = set(at)
    torch.set_num_threads(1)
    rp = load_run_policy(args.run_dir, args.checkpoint)
    e = rp.cfg.eval
    grid_eps = grid_episodes(list(e.grid_mm), e.trials, e.seed)
    if max(episodes) >= len(grid_eps):
        print(f"critic_slice: --episodes={args.episodes}: allowed: 0 to {len(grid_eps) - 1}", file=sys.stderr)
        return 2
    grid = np.linspace(-1.0, 1.0, args.points)
    print(f"{args.run_dir} ({rp.path.name}, gamma {rp.cfg.algo.gamma}); Q slices at action values "
          f"{', '.join(f'{v:+.2f}' for v in grid)}\n")
    print("| episode | decision | tip - goal (mm) | reward | hold value | axis | policy action | Q(policy) | "
          "Q along the axis | best slice value |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for ep in episodes:
        seed, offset_mm, _ = grid_eps[ep]
        rows = slice_episode(rp, seed, offset_mm, at, args.points)
        for r in rows:
            q = r["q_slice"]
            d = ", ".join(f"{v:+.1f}" for v in r["tip_minus_goal_mm"])
            print(f"| {ep} | {r['decision']} | {d} | {r['reward']:.2f} | {r['hold_value']:,.0f} | {r['axis']} | "
                  f"{r['policy_action']:+.3f} | {r['q_policy']:,.1f} | {' '.join(f'{v:.1f}' for v in q)} | "
                  f"{grid[int(np.argmax(q))]:+.2f} |")
        missing = sorted(at - {r["decision"] for r in rows})
        if missing:
            print(f"\nepisode {ep} ended before decision(s) {', '.join(map(str, missing))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
