"""Fault injection for `python -m parl.main`: faults at random points of a short training, each
followed by a rerun of the same command, until the run finishes; then its train.csv and eval.csv
must equal an uninterrupted run's (train.csv's wall_time column aside): nothing lost, nothing
duplicated.

    python scripts/fault_injection.py --trials 20 --seed 0 --out /tmp/faults   # the long version

Faults (one is drawn per attempt):
  kill           SIGKILL at a uniformly random moment of the attempt
  kill_in_write  SIGKILL while checkpoint.pt is being written (its .tmp file exists)
  torn_checkpoint  SIGKILL at a random moment, then checkpoint.pt truncated at a random byte
                 (the plain rerun must refuse, exit 2, naming resume_checkpoint=previous; the
                 rerun with it continues from checkpoint.prev.pt; drawn only once that exists)
  torn_csv       SIGKILL at a random moment, then half a row appended to train.csv
Prints one JSON summary (trials, attempts, faults by kind, rows compared, mismatches) and exits 1
on any mismatch or unexpected exit. tests/test_fault_injection.py runs a small version.
"""
from __future__ import annotations

import argparse
import csv
import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# 0.5 s episodes, 4 evaluations: train.csv rows between checkpoints, and a checkpoint.prev.pt.
COMMON = ["action=tcp_vel", "experiment=smoke", "seed=2", "budget.amount=6000", "eval.every=1500",
          "env.task.timeout=0.5", "env.task.success_hold=0.1"]
FAULTS = ("kill", "kill_in_write", "torn_checkpoint", "torn_csv")


def rows(p: Path) -> list[dict]:
    if not p.is_file():
        return []
    with open(p, newline="") as f:
        return list(csv.DictReader(f))


def no_wall(rs):
    return [{k: v for k, v in r.items() if k != "wall_time"} for r in rs]


def command(run: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "parl.main", *COMMON, *extra, f"hydra.run.dir={run}"]


def finished(run: Path) -> bool:
    try:
        return bool(json.loads((run / "summary.json").read_text()).get("finished"))
    except (OSError, ValueError):
        return False


def reference(out: Path) -> Path:
    ref = out / "reference"
    if not finished(ref):
        subprocess.run(command(ref), cwd=ROOT, check=True, capture_output=True, timeout=600)
    return ref


def refused_torn(run: Path) -> None:
    """After a torn checkpoint.pt the plain rerun stops (exit 2) with the reason and the way on; a
    silent fall back to checkpoint.prev.pt would be a RuntimeError here."""
    p = subprocess.run(command(run), cwd=ROOT, capture_output=True, text=True, timeout=600)
    if p.returncode != 2 or "resume_checkpoint=previous" not in p.stderr or "Traceback" in p.stderr:
        raise RuntimeError(f"a torn checkpoint.pt: rerun exited {p.returncode}, not 2 naming "
                           f"resume_checkpoint=previous: {p.stderr[-2000:]}")


def attempt(run: Path, fault: str, rng: random.Random, duration: float, *extra: str) -> str:
    """One attempt with `fault`; returns what happened ('finished', 'killed', 'torn', ...)."""
    p = subprocess.Popen(command(run, *extra), cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    t0, at = time.time(), rng.uniform(0.0, duration)
    while p.poll() is None:
        due = (run / "checkpoint.pt.tmp").exists() if fault == "kill_in_write" else time.time() - t0 >= at
        if due or time.time() - t0 > 4 * duration + 60:
            os.kill(p.pid, signal.SIGKILL)
            p.wait()
            break
        time.sleep(0.002)
    err = p.stderr.read()
    if p.returncode == 0:
        return "finished"
    if p.returncode != -signal.SIGKILL:
        raise RuntimeError(f"attempt exited {p.returncode}: {err[-2000:]}")
    if finished(run):
        # killed after summary.json said finished: the run's work was done, and a rerun skips it;
        # tearing its files now would be damage after the fact, not a fault during training
        return "finished"
    if fault == "torn_checkpoint" and (run / "checkpoint.pt").is_file():
        # a new, shorter file in its place (not truncation in place: checkpoint.prev.pt may be a
        # hard link to the same inode for an instant during a save)
        data = (run / "checkpoint.pt").read_bytes()
        (run / "torn.tmp").write_bytes(data[: rng.randrange(1, max(2, len(data)))])
        os.replace(run / "torn.tmp", run / "checkpoint.pt")
        return "torn"
    if fault == "torn_csv" and (run / "train.csv").is_file():
        with open(run / "train.csv", "a") as f:
            f.write("123,45,")
    return "killed"


def trial(out: Path, k: int, rng: random.Random, duration: float, counts: dict, max_attempts: int = 12) -> dict:
    run = out / f"trial_{k:03d}"
    extra = ()
    for n in range(max_attempts):
        has_prev = (run / "checkpoint.prev.pt").is_file()
        fault = rng.choice([f for f in FAULTS if f != "torn_checkpoint" or has_prev])
        if n == max_attempts - 1 or rng.random() < 0.25:
            fault = "none"     # let some attempts run to the end
        what = attempt(run, fault, rng, duration, *extra) if fault != "none" else attempt(run, "kill", rng, 1e9, *extra)
        counts["attempts"] += 1
        extra = ()
        if what == "torn":   # the user's move: read the refusal, then ask for the previous checkpoint
            refused_torn(run)
            counts["refused_torn_checkpoints"] = counts.get("refused_torn_checkpoints", 0) + 1
            extra = ("resume_checkpoint=previous",)
        if what in ("killed", "torn"):
            counts["faults"][fault] = counts["faults"].get(fault, 0) + 1
        if what == "finished" and finished(run):
            return {"run": str(run), "attempts": n + 1}
    raise RuntimeError(f"{run}: not finished after {max_attempts} attempts")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    ref = reference(args.out)
    duration = max(5.0, time.time() - t0)      # one uninterrupted attempt's wall time
    want_eval, want_train = rows(ref / "eval.csv"), no_wall(rows(ref / "train.csv"))
    rng = random.Random(args.seed)
    counts = {"trials": 0, "attempts": 0, "faults": {}, "rows_compared": 0, "mismatches": [], "errors": []}
    for k in range(args.trials):
        try:
            t = trial(args.out, k, rng, duration, counts)
        except RuntimeError as e:    # an attempt that exited with an error, or never finished
            counts["errors"].append(f"trial {k}: {e}")
            continue
        run = Path(t["run"])
        got_eval, got_train = rows(run / "eval.csv"), no_wall(rows(run / "train.csv"))
        counts["trials"] += 1
        counts["rows_compared"] += len(got_eval) + len(got_train)
        if got_eval != want_eval or got_train != want_train:
            counts["mismatches"].append(run.name)
    counts["reference_rows"] = {"eval": len(want_eval), "train": len(want_train)}
    counts["wall_s"] = round(time.time() - t0, 1)
    print(json.dumps(counts, indent=2))
    return 1 if counts["mismatches"] or counts["errors"] else 0


if __name__ == "__main__":
    sys.exit(main())
