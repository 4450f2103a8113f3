"""Where does an evaluation episode's peak force come from?

  python scripts/peak_force_events.py RUN_DIR [--checkpoint best|last|PATH] [--episodes 0,13,26]

Replays evaluation grid episodes (same seeds and hole offsets as the evaluation, parl.rollout.grid)
with the policy's deterministic actions and prints, per episode, the tick of the peak measured
force (|F| of the F/T sensor, the motion-quality metric's quantity), where the peg tip was then
relative to the goal (z = +goal depth is the block's top surface, z near 0 the hole's bottom
region), and the tip speed 10 ms before: an impact's peak grows with the speed it lands at, a
press does not. Use it when a force figure disagrees with expectations, before explaining it.
"""
from __future__ import annotations

import argparse
import sys

import numpy as np
import torch

from parl.rollout.grid import grid_episodes, run_grid_episode
from parl.training.checkpoint import load_run_policy

BEFORE_S = 0.010   # the landing speed is read this long before the peak


def peak_event(traj: dict, dt: float) -> dict:
    """The peak of |F| (first three sensor components) in one episode's per-tick trajectory."""
    f = np.linalg.norm(np.asarray(traj["force"])[:, :3], axis=1)
    i = int(np.argmax(f))
    j = max(0, i - int(round(BEFORE_S / dt)))
    return {"tick": i, "t": float(traj["t"][i]), "duration": float(traj["t"][-1]), "peak_N": float(f[i]),
            "tip_minus_goal_mm": 1000.0 * (np.asarray(traj["pos"][i]) - np.asarray(traj["goal"])),
            "speed_before_mm_s": 1000.0 * float(np.linalg.norm(traj["vel"][j])), "success": bool(traj["success"])}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run_dir")
    ap.add_argument("--checkpoint", default="best", help="best, last or a path to a .pt file")
    ap.add_argument("--episodes", default="0,13,26", help="comma-separated evaluation episode indices")
    args = ap.parse_args(argv)
    try:
        episodes = [int(v) for v in args.episodes.split(",") if v.strip()]
    except ValueError:
        episodes = []
    torch.set_num_threads(1)
    rp = load_run_policy(args.run_dir, args.checkpoint)
    e = rp.cfg.eval
    eps = grid_episodes(list(e.grid_mm), e.trials, e.seed)
    if not episodes or min(episodes) < 0 or max(episodes) >= len(eps):
        print(f"peak_force_events: --episodes={args.episodes!r}: allowed: comma-separated integers 0 to "
              f"{len(eps) - 1}", file=sys.stderr)
        return 2
    dt = float(rp.env.base_env.sim.dt)
    act = rp.learner.deterministic_policy()
    print(f"{args.run_dir} ({rp.path.name})\n")
    print("| episode | hole mm | success | peak force (N) | at t (s) of | tip - goal at the peak (mm) | "
          f"tip speed {1000 * BEFORE_S:.0f} ms before (mm/s) |")
    print("|---|---|---|---|---|---|---|")
    for k in episodes:
        seed, (gx, gy), _ = eps[k]
        traj, _ = run_grid_episode(rp.env, act, seed, np.array([gx, gy]) / 1000.0)
        p = peak_event(traj, dt)
        d = ", ".join(f"{v:+.1f}" for v in p["tip_minus_goal_mm"])
        print(f"| {k} | {gx:+.0f}, {gy:+.0f} | {'yes' if p['success'] else 'no'} | {p['peak_N']:.1f} | "
              f"{p['t']:.3f} of {p['duration']:.2f} | {d} | {p['speed_before_mm_s']:.0f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
