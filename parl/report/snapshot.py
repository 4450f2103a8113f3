"""`python -m parl.report.snapshot SWEEP_OR_RUN_DIR ... --out DEST`: copy the small files of each
run (config.yaml, train.csv, eval.csv, summary.json when the run has one) into DEST/<action>_s<seed>/,
for committing next to a report: checkpoints, trajectories and logger folders stay behind.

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

from parl.report.load import ReportError, find_run_dirs

SMALL_FILES = ("config.yaml", "train.csv", "eval.csv", "summary.json")


def snapshot_name(run_dir: Path) -> str:
    cfg = OmegaConf.load(run_dir / "config.yaml")
    return f"{cfg.action.name}_s{cfg.seed}"


def snapshot(paths, out: Path) -> list[tuple[Path, Path, list[str]]]:
    """(run dir, its snapshot dir, the files copied) per run. ReportError on a name clash."""
    dirs = find_run_dirs(paths)
    names = [snapshot_name(d) for d in dirs]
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
        done.append((d, dest, copied))
    return done


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m parl.report.snapshot", description=__doc__.split("\n\n")[0])
    ap.add_argument("paths", nargs="+", type=Path, help="sweep dirs or run dirs")
    ap.add_argument("--out", type=Path, required=True, help="destination folder (one subfolder per run)")
    args = ap.parse_args(argv)
    try:
        done = snapshot(args.paths, args.out)
    except ReportError as e:
        print(f"parl.report.snapshot: {e}", file=sys.stderr)
        return 2
    for d, dest, copied in done:
        print(f"{dest}: {', '.join(copied)}  (from {d})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
