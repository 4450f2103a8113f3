"""Scripted policies on the 27-episode evaluation grid (conf/eval/grid.yaml: hole offsets
{-50, 0, 50} mm per axis, 3 trials, episode k seeded eval.seed + k, Table I noise on), with the
motion-quality metrics of parl.evaluation.metrics: the scripted-policy figures of docs/design.md,
"Metrics" (what the tiled block moved).

    PYTHONPATH=. OMP_NUM_THREADS=1 python docs/results/fidelity_v2/fidelity_grid.py [--policies apf tcp_vel] [--label txt] [--xml scene.xml]
"""
from __future__ import annotations

import argparse
import itertools
import time

import numpy as np
import torch

from parl.envs.factory import make_env
from parl.evaluation.registry import aggregate, episode_metrics
from parl.replay.scripted import make_policy

KEYS = ("success_rate", "final_distance", "peak_force", "peak_force_filtered", "peak_force_true",
        "torque_variation", "rms_acceleration", "rms_acceleration_100hz")


def run(policy_name: str, seed: int = 12345, grid_mm=(-50.0, 0.0, 50.0), trials: int = 3) -> dict:
    from torchrl.envs.utils import step_mdp

    pol = make_policy(policy_name)
    env = make_env(pol.action, seed=0)
    base = env.base_env
    rows, k = [], 0
    for gx, gy in itertools.product(grid_mm, grid_mm):
        for _ in range(trials):
            env.set_seed(seed + k)
            td = env.reset(hole_offset=np.array([gx, gy]) / 1000.0)
            pol.reset(env)
            with torch.no_grad():
                while True:
                    td.set("action", pol(td))
                    td = env.step(td)
                    if bool(td.get(("next", "done")).item()):
                        break
                    td = step_mdp(td)
            tr = base.episode_trajectory()
            rows.append(episode_metrics(tr, tr["goal"], tr["success"], success_time=tr["success_time"]))
            k += 1
    env.close()
    return aggregate(rows)


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--policies", nargs="+", default=["apf", "tcp_vel"])
    p.add_argument("--label", default="")
    p.add_argument("--xml", default=None, help="scene file instead of assets/peg_in_hole.xml")
    a = p.parse_args()
    if a.xml:
        from pathlib import Path

        from parl.tasks.peg_in_hole.task import PegInHoleTask
        PegInHoleTask.scene_xml = lambda self: Path(a.xml).read_text()   # this scene file instead of the built one
    torch.set_num_threads(1)
    print(f"# {a.label}")
    print("| policy | success | final dist mm | peak F N (meas.) | peak F N (100 Hz LP) | peak F N (true) "
          "| D_tau N m | A_RMS 1 kHz | A_RMS 100 Hz | wall s |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name in a.policies:
        t0 = time.perf_counter()
        r = run(name)
        print(f"| {name} | {r['success_rate']:.3f} | {1e3 * r['final_distance']:.2f} | {r['peak_force']:.2f} | "
              f"{r['peak_force_filtered']:.2f} | {r['peak_force_true']:.2f} | {r['torque_variation']:.4f} | "
              f"{r['rms_acceleration']:.3f} | {r['rms_acceleration_100hz']:.3f} | {time.perf_counter() - t0:.0f} |",
              flush=True)


if __name__ == "__main__":
    main()
