"""Soak test: run one real training for a fixed wall-clock time and sample its memory and file
descriptors, to catch leaks that short tests cannot. Script, not test (it takes 30 minutes).

    .venv/bin/python scripts/soak.py --minutes 30 --out outputs/soak [-- extra parl.main overrides]

Prints and writes soak.json: RSS and open-fd samples over time and the growth from the end of a
warm-up window (default: the first 20% of the samples) to the end.
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path


def rss_mib(pid: int) -> float:
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def open_fds(pid: int) -> int:
    return len(os.listdir(f"/proc/{pid}/fd"))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--minutes", type=float, default=30.0)
    ap.add_argument("--every", type=float, default=10.0, help="sampling period, s")
    ap.add_argument("--warmup-fraction", type=float, default=0.2)
    ap.add_argument("--out", default="outputs/soak")
    ap.add_argument("overrides", nargs="*", help="parl.main overrides (default: a tcp_vel run with frequent evals)")
    a = ap.parse_args()
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    overrides = a.overrides or ["action=tcp_vel", "budget.unit=physics_steps", "budget.amount=100000000", "algo.warmup_decisions=2000",
                                "eval.every=200000", "eval.grid_mm=[0.0]", "eval.trials=1",
                                "logger=csv", "progress=false"]
    cmd = [sys.executable, "-m", "parl.main", *overrides, f"hydra.run.dir={out / 'run'}"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=open(out / "stderr.log", "w"))
    samples = []
    t0 = time.time()
    try:
        while time.time() - t0 < 60 * a.minutes and proc.poll() is None:
            samples.append({"t": round(time.time() - t0, 1), "rss_mib": rss_mib(proc.pid), "fds": open_fds(proc.pid)})
            time.sleep(a.every)
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=120)
            except subprocess.TimeoutExpired:
                proc.kill()
    if len(samples) < 3:
        print("soak: too few samples (the training ended early?); see", out / "stderr.log", file=sys.stderr)
        return 1
    k = max(1, int(len(samples) * a.warmup_fraction))
    base, end = samples[k - 1], samples[-1]
    result = {"command": cmd, "minutes": a.minutes, "samples": samples, "after_warmup": base, "end": end,
              "rss_growth_pct": 100.0 * (end["rss_mib"] - base["rss_mib"]) / base["rss_mib"],
              "fd_growth": end["fds"] - base["fds"], "peak_rss_mib": max(s["rss_mib"] for s in samples)}
    (out / "soak.json").write_text(json.dumps(result, indent=2))
    print(f"soak: {len(samples)} samples over {end['t']:.0f} s; RSS {base['rss_mib']:.0f} -> {end['rss_mib']:.0f} MiB "
          f"({result['rss_growth_pct']:+.1f}% after warm-up), open fds {base['fds']} -> {end['fds']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
