"""Evaluate one trained checkpoint on the 27-episode grid in several simulated worlds (issue #13):
the scene file and the APF eps are swapped, the policy and the evaluation seeds are not.

    PYTHONPATH=. OMP_NUM_THREADS=1 python docs/results/fidelity_v2/eval_checkpoint_worlds.py RUN_DIR \
        [--xml label=path ...] [--eps-mm label=mm ...]

Each --xml runs the grid with the run's own action config (its eps, e.g. the pre-#13 1e-6
normalized); each --eps-mm additionally replaces the APF eps by eps_mm (on the last --xml scene).
"""
from __future__ import annotations

import argparse

import numpy as np
import torch
from omegaconf import OmegaConf

from parl.rollout.grid import evaluate
from parl.evaluation.registry import aggregate
from parl.training.checkpoint import build_policy, read_checkpoint

KEYS = ("success_rate", "final_distance", "peak_force", "peak_force_filtered", "peak_force_true",
        "torque_variation", "rms_acceleration", "rms_acceleration_100hz")


def grid(cfg, ck, path, xml):
    from pathlib import Path

    from parl.tasks.peg_in_hole.task import PegInHoleTask
    built = PegInHoleTask.scene_xml
    PegInHoleTask.scene_xml = lambda self: Path(xml).read_text()    # this scene file instead of the built one
    try:
        env, learner = build_policy(cfg, ck, path)
        e = cfg.eval
        rows, _ = evaluate(env, learner.deterministic_policy(), list(e.grid_mm), int(e.trials), int(e.seed), 0.001)
        env.close()
    finally:
        PegInHoleTask.scene_xml = built
    return aggregate(rows)


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("run_dir")
    p.add_argument("--xml", nargs="+", default=["current=assets/peg_in_hole.xml"])
    p.add_argument("--eps-mm", nargs="*", default=[])
    a = p.parse_args()
    torch.set_num_threads(1)
    cfg, ck, path = read_checkpoint(a.run_dir, "best")
    print(f"# checkpoint {path.resolve()} at physics step {ck.get('physics_step')}; "
          f"training eval: {ck.get('eval')}")
    print("| world | success | final dist mm | peak F N (meas.) | peak F N (100 Hz LP) | peak F N (true) "
          "| D_tau N m | A_RMS 1 kHz | A_RMS 100 Hz |")
    print("|---|---|---|---|---|---|---|---|---|")
    runs = [(lab, path, None) for lab, path in (x.split("=", 1) for x in a.xml)]
    last = runs[-1][1]
    runs += [(f"{runs[-1][0]} + eps_mm {mm}", last, float(mm)) for mm in (x.split("=", 1)[1] for x in a.eps_mm)]
    for label, xml, eps_mm in runs:
        c = OmegaConf.create(OmegaConf.to_container(cfg, resolve=True))
        if eps_mm is not None:
            c.action.pop("eps", None)
            c.action["eps_mm"] = eps_mm
        r = grid(c, ck, path, xml)
        print(f"| {label} | {r['success_rate']:.3f} | {1e3 * r['final_distance']:.2f} | {r['peak_force']:.2f} | "
              f"{r['peak_force_filtered']:.2f} | {r['peak_force_true']:.2f} | {r['torque_variation']:.4f} | "
              f"{r['rms_acceleration']:.3f} | {r['rms_acceleration_100hz']:.3f} |", flush=True)


if __name__ == "__main__":
    main()
