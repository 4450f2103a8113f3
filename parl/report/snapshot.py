"""`python -m parl.report.snapshot SWEEP_OR_RUN_DIR ... --out DEST`: copy the small files of each
run (config.yaml, train.csv, eval.csv, summary.json when the run has one) into DEST/<action>_s<seed>/
(--by-condition: DEST/<condition>_s<seed>/), with the held-out evaluation's files and exported
policies where the run has them (parl.replay.heldout), for committing next to a report:
checkpoints, trajectories and logger folders stay behind.

`parl.report`, `parl.report.status` and the notebooks read DEST like a sweep dir. A name that two
runs would share (the same action and seed under different sweeps) is refused rather than
overwritten. Exit status 2 on bad input.
"""
from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

from omegaconf import OmegaConf

from parl.report.conditions import condition
from parl.report.load import ReportError, find_run_dirs, load_run
from parl.report.summary import best_checkpoint

SMALL_FILES = ("config.yaml", "train.csv", "eval.csv", "summary.json")
# What parl.replay.heldout adds to a run: its rows and figures, and the exported policies of
# the selected and the last checkpoint, so the evidence can be re-evaluated and deployed.
HELDOUT_FILES = ("heldout.csv", "heldout.json")
EXPORT_DIRS = ("export_selected", "export_last")
# Of an export, what the robot runtime reads (policy.json + the weights as data, ~330 kB); the
# torch.export program policy.pt2 (~340 kB, for C++ robot PCs) is rebuilt by parl.export.
EXPORT_FILES = ("policy.json", "policy.safetensors")


def snapshot_name(run_dir: Path, by_condition: bool = False) -> str:
    """<action>_s<seed>, or with by_condition <condition>_s<seed> (parl.report.conditions; spaces and
    commas become '_'), so ablations of one interface in one sweep get names of their own."""
    cfg = OmegaConf.load(run_dir / "config.yaml")
    if not by_condition:
        return f"{cfg.action.name}_s{cfg.seed}"
    name = condition(OmegaConf.to_container(cfg, resolve=True))
    return "".join(c if c.isalnum() or c in "+-." else "_" for c in name).replace("__", "_") + f"_s{cfg.seed}"


def copy_best_trajectory(run_dir: Path, dest: Path) -> list[str]:
    """The saved evaluation trajectories of the run's best checkpoint (best.pt's rule), ~1-2 MB:
    what the notebooks' trajectory cells draw."""
    best = best_checkpoint(load_run(run_dir))
    src = run_dir / "trajectories" / f"eval_{int(best['step']):09d}.npz" if best else None
    if src is None or not src.is_file():
        return []
    (dest / "trajectories").mkdir(exist_ok=True)
    shutil.copy2(src, dest / "trajectories" / src.name)
    return [f"trajectories/{src.name}"]


def snapshot(paths, out: Path, by_condition: bool = False, with_trajectories: bool = False
             ) -> list[tuple[Path, Path, list[str]]]:
    """(run dir, its snapshot dir, the files copied) per run. ReportError on a name clash."""
    dirs = find_run_dirs(paths)
    names = [snapshot_name(d, by_condition) for d in dirs]
    clash = sorted({n for n in names if names.count(n) > 1})
    if clash:
        raise ReportError(f"several runs would be snapshot as {', '.join(clash)}; snapshot one sweep at a time")
    done = []
    for d, n in zip(dirs, names):
        dest = out / n
        dest.mkdir(parents=True, exist_ok=True)
        copied = []
        for f in SMALL_FILES:
            if (d / f).is_file():
                shutil.copy2(d / f, dest / f)
                copied.append(f)
            elif (dest / f).is_file():   # e.g. summary.json of an earlier stop, the run now unfinished
                (dest / f).unlink()
        for f in HELDOUT_FILES:
            if (d / f).is_file():
                shutil.copy2(d / f, dest / f)
                copied.append(f)
        for sub in EXPORT_DIRS:
            if (d / sub).is_dir():
                (dest / sub).mkdir(exist_ok=True)
                for f in EXPORT_FILES:
                    if (d / sub / f).is_file():
                        shutil.copy2(d / sub / f, dest / sub / f)
                (dest / sub / "policy.pt2").unlink(missing_ok=True)   # an older snapshot's copy
                copied.append(sub + "/")
        if with_trajectories:
            copied += copy_best_trajectory(d, dest)
        done.append((d, dest, copied))
    return done


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m parl.report.snapshot", description=__doc__.split("\n\n")[0])
    ap.add_argument("paths", nargs="+", type=Path, help="sweep dirs or run dirs")
    ap.add_argument("--out", type=Path, required=True, help="destination folder (one subfolder per run)")
    ap.add_argument("--by-condition", action="store_true",
                    help="name the copies <condition>_s<seed> (ablations of one interface in one sweep)")
    ap.add_argument("--trajectories", action="store_true",
                    help="also copy each run's best-checkpoint evaluation trajectories (~1-2 MB a run)")
    args = ap.parse_args(argv)
    try:
        done = snapshot(args.paths, args.out, args.by_condition, args.trajectories)
    except ReportError as e:
        print(f"parl.report.snapshot: {e}", file=sys.stderr)
        return 2
    for d, dest, copied in done:
        print(f"{dest}: {', '.join(copied)}  (from {d})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
