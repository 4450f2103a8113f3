"""The scripted sanity policies of parl.replay.scripted on task=surface_following: the 3x3 grid of
path offsets (-50, 0, 50 mm), one episode per cell, on the nominal flat plate with an exact
estimate (frozen noise) and on drawn plates (height, tilt, the 1 mm estimate error, observation
and F/T noise: the task's defaults), through parl.replay.scripted.run_grid.

    python docs/results/surface_following/surface_following_scripted.py [--policies apf_direct tcp_vel_force apf_hover tcp_vel_direct]
        [--seed 0] [--json out.json]
"""
from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--policies", nargs="+", default=["apf_direct", "tcp_vel_force", "apf_hover", "tcp_vel_direct"])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    from parl.config import compose, task_config
    from parl.replay.scripted import run_grid

    base = task_config(compose(["task=surface_following"], check=False))
    rows = []
    print("plate | policy | success | force abort | band short at the end | timed out | path covered | "
          "covered in band | time in band | peak force N | mean time s")
    for plate in ("frozen", "drawn"):
        frozen = plate == "frozen"
        task = dataclasses.replace(base, frozen_noise=frozen)
        std = 0.0 if frozen else base.goal_estimate_std
        for name in a.policies:
            res = run_grid(name, estimate_error_std=std, seed=a.seed, frozen_noise=frozen, task=task)
            timed_out = [r.sim_time >= task.timeout - 1e-9 and not r.success for r in res]
            ended = [not r.success and not t and not r.sim_error for r, t in zip(res, timed_out)]
            # the kernel ends an episode at the path's end with too little of it in the band, or on a force abort
            at_end = (task.path_length - task.end_tol) / task.path_length - 1e-9
            short = [e and r.metrics["path_progress"] >= at_end for r, e in zip(res, ended)]
            aborted = [e and not b for e, b in zip(ended, short)]
            mean = lambda k: float(np.mean([r.metrics[k] for r in res]))   # noqa: E731
            row = {"plate": plate, "policy": name, "success": sum(r.success for r in res), "episodes": len(res),
                   "aborted": int(sum(aborted)), "band_short_at_end": int(sum(short)), "timed_out": int(sum(timed_out)),
                   "path_progress": mean("path_progress"), "band_path_fraction": mean("band_path_fraction"),
                   "band_time_fraction": mean("band_time_fraction"), "peak_force_N": mean("peak_force"),
                   "mean_sim_time_s": float(np.mean([r.sim_time for r in res]))}
            rows.append(row)
            print(f"{plate} | {name} | {row['success']}/{row['episodes']} | {row['aborted']} | "
                  f"{row['band_short_at_end']} | {row['timed_out']} | "
                  f"{row['path_progress']:.3f} | {row['band_path_fraction']:.3f} | {row['band_time_fraction']:.3f} | "
                  f"{row['peak_force_N']:.1f} | {row['mean_sim_time_s']:.2f}", flush=True)
    if a.json:
        Path(a.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
