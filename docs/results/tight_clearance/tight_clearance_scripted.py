"""The scripted sanity policies of parl.replay.scripted (each interface's law aiming straight at the
estimated goal, no search) on two task presets' blocks: how much of a grid they insert when the
goal estimate is exact and when it carries Table I's 1.5 mm error.

    python docs/results/tight_clearance/tight_clearance_scripted.py [--presets peg_in_hole peg_in_hole_tight]
        [--policies apf tcp_vel tcp_pose] [--errors 0 0.0015] [--seed 0] [--json out.json]
"""
from __future__ import annotations

import argparse
import dataclasses
import json

import numpy as np


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--presets", nargs="+", default=["peg_in_hole", "peg_in_hole_tight"])
    ap.add_argument("--policies", nargs="+", default=["apf", "tcp_vel", "tcp_pose"])
    ap.add_argument("--errors", nargs="+", type=float, default=[0.0, 0.0015])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    from parl.config import compose, task_config
    from parl.envs.factory import make_env
    from parl.replay.scripted import GRID_MM, make_policy, run_scripted_episode

    rows = []
    for preset in a.presets:
        base = task_config(compose([f"task={preset}", "experiment=smoke"], check=False))
        for std in a.errors:
            task = dataclasses.replace(base, goal_estimate_std=std, timeout=20.0, success_hold=2.0)
            for name in a.policies:
                policy = make_policy(name)
                env = make_env(policy.action, task=task, seed=a.seed)
                rng = np.random.default_rng(a.seed)
                ok, dist, peak = [], [], []
                for x in GRID_MM:
                    for y in GRID_MM:
                        err = rng.normal(0.0, std, size=2) if std > 0 else np.zeros(2)
                        r = run_scripted_episode(env, policy, np.array([x, y]) * 1e-3, err)
                        ok.append(r["success"])
                        dist.append(1e3 * r["final_distance"])
                        peak.append(r["peak_force"])
                env.close()
                row = {"preset": preset, "estimate_error_std_mm": 1e3 * std, "policy": name,
                       "success": int(sum(ok)), "episodes": len(ok), "mean_final_distance_mm": float(np.mean(dist)),
                       "mean_peak_force_N": float(np.mean(peak))}
                rows.append(row)
                print(" | ".join(f"{v:.2f}" if isinstance(v, float) else str(v) for v in row.values()), flush=True)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rows, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
