"""Does the impedance law on franky's side change what a variable-impedance policy does on the FR3?

  python scripts/fr3_impedance_variants.py RUN_DIR [--artifact DIR] [--out CSV]

Runs an exported policy (default RUN_DIR/export_selected) on franky-sim's FR3 with its joint
friction removed, under parl's simulated cell's speed and lead limits (the transfer check's), from
the transfer check's 9 starts and seeds (parl.replay.transfer), once per variant of the law:

  franky          franky's Cartesian impedance, a gain change low-passed with franky's 0.1 s
                  time constant (FrankyRobot's default)
  franky_2ms      the same with a 2 ms time constant (VICES's gains switch at once in training)
  parl            parl's own impedance kernel in a torque motion (FrankyRobot law="parl": a gain
                  change applies at the next 1 ms tick, as in training)

Prints per variant successes, mean peak force and mean completion time; --out writes the trials.
Needs the [robot] extra; one trial at a time (one franky-sim server on 127.0.0.1).
"""
from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import torch
from omegaconf import OmegaConf

from parl.config import env_kwargs
from parl.config.upgrade import upgrade_config
from parl.replay.cell_trial import run_franky_trial
from parl.replay.transfer import BASE_SEED, grid_offsets, summarize

VARIANTS = {"franky": {}, "franky_2ms": {"gains_time_constant": 0.002}, "parl": {"law": "parl"}}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run_dir", type=Path, help="a run dir with config.yaml (a committed run's copy will do)")
    ap.add_argument("--artifact", type=Path, default=None, help="policy export (default: RUN_DIR/export_selected)")
    ap.add_argument("--out", type=Path, default=None, help="trials CSV to write")
    a = ap.parse_args(argv)
    art = a.artifact or a.run_dir / "export_selected"
    if not (art / "policy.json").is_file() or not (a.run_dir / "config.yaml").is_file():
        print(f"fr3_impedance_variants: need {a.run_dir}/config.yaml and {art}/policy.json", file=sys.stderr)
        return 2
    torch.set_num_threads(1)
    cfg = upgrade_config(OmegaConf.load(a.run_dir / "config.yaml"))
    kw = env_kwargs(cfg)
    half = max(abs(float(x)) for x in cfg.eval.grid_mm)
    rows = []
    for name, options in VARIANTS.items():
        for k, start in enumerate(grid_offsets(3, half)):
            r = run_franky_trial(str(art), kw["task"], kw["gains"], start, BASE_SEED + k, joint_friction=0.0,
                                 robot_options=options)
            rows.append({"condition": name, "trial": k, "start_dx_mm": start[0], "start_dy_mm": start[1], **r})
    for s in summarize(rows, list(VARIANTS)):
        print(f"{s['condition']:<11} {round(s['success_rate'] * s['trials'])}/{s['trials']}  "
              f"peak force {s['peak_force']:.1f} N  completion {s['completion_time']:.2f} s")
    if a.out is not None:
        with open(a.out, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
