"""`python -m parl.report.transfer_table SOURCE ... --out DIR`: the transfer checks of several
methods (parl.replay.transfer, one output dir per method) as one table: per condition and method,
successes of trials, mean final distance, mean peak force and safety stops.

SOURCE is `NAME=DIR` (DIR holds one method's trials.csv and summary.csv) or a sweep dir whose
`transfer_<action>/` subdirs are taken, as scripts/equal_time.sh writes them. Writes
DIR/transfer_table.csv (one row per method and condition) and DIR/transfer_table.md (conditions
as rows, methods as columns). A safety stop is a trial with a non-empty sim_error: the runtime
refused a command outside its bounds, or the simulator's guards ended the trial (torque limit,
unstable state), as a real robot's reflex would. Exit status 2 on missing or malformed input.
"""
from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path

from parl.report.load import label

COLUMNS = ["method", "condition", "success", "trials", "final_distance_mm", "peak_force_N", "completion_s",
           "safety_stops"]
# summary.csv's common columns; any other is the task's own record (surface following's
# path_progress, band_path_fraction, band_time_fraction: means over the trials), carried over
SUMMARY_COMMON = ("condition", "trials", "success_rate", "final_distance_mm", "peak_force", "completion_time")


class TransferTableError(ValueError):
    pass


def sources(args: list[str]) -> dict[str, Path]:
    """{method: transfer output dir}, in the order given (a sweep dir: its transfer_* subdirs, sorted)."""
    out: dict[str, Path] = {}
    for a in args:
        name, sep, d = a.partition("=")
        if sep:
            found = {name: Path(d)}
        else:
            found = {p.name[len("transfer_"):]: p for p in sorted(Path(a).glob("transfer_*")) if p.is_dir()}
            if not found:
                raise TransferTableError(f"{a}: no transfer_<action>/ dir inside; give NAME=DIR or a sweep dir "
                                         "that scripts/equal_time.sh has run the transfer check in")
        for n, p in found.items():
            if n in out:
                raise TransferTableError(f"method {n!r} given twice ({out[n]} and {p})")
            out[n] = p
    return out


def _read(path: Path) -> list[dict]:
    try:
        with open(path, newline="") as f:
            return list(csv.DictReader(f))
    except OSError as e:
        raise TransferTableError(f"{path}: {e.strerror or e}") from None


def method_rows(method: str, d: Path) -> list[dict]:
    summary, trials = _read(d / "summary.csv"), _read(d / "trials.csv")
    out = []
    for s in summary:
        try:
            c, n = s["condition"], int(s["trials"])
            ok = round(float(s["success_rate"]) * n)
            done = float(s["completion_time"])
            out.append({"method": method, "condition": c, "success": ok, "trials": n,
                        "final_distance_mm": round(float(s["final_distance_mm"]), 1),
                        "peak_force_N": round(float(s["peak_force"]), 1),
                        "completion_s": "" if math.isnan(done) else round(done, 2),
                        "safety_stops": sum(1 for t in trials if t["condition"] == c and t.get("sim_error", "").strip()),
                        **{k: round(float(v), 3) for k, v in s.items() if k not in SUMMARY_COMMON}})
        except (KeyError, ValueError) as e:
            raise TransferTableError(f"{d / 'summary.csv'}: malformed row {s} ({e})") from None
    return out


def record_keys(rows: list[dict]) -> list[str]:
    """The task's record columns the rows carry, in first-seen order."""
    return list(dict.fromkeys(k for r in rows for k in r if k not in COLUMNS))


def cell(r: dict) -> str:
    stops = f", {r['safety_stops']} stops" if r["safety_stops"] else ""
    record = "".join(f", {k.replace('_', ' ')} {v:.2f}" for k, v in r.items() if k not in COLUMNS)
    return f"{r['success']}/{r['trials']}, {r['final_distance_mm']:.1f} mm, {r['peak_force_N']:.1f} N{record}{stops}"


def markdown(rows: list[dict]) -> str:
    methods = list(dict.fromkeys(r["method"] for r in rows))
    conds = list(dict.fromkeys(r["condition"] for r in rows))
    by = {(r["method"], r["condition"]): r for r in rows}
    lines = ["| condition | " + " | ".join(label(m) for m in methods) + " |", "|" + "---|" * (len(methods) + 1)]
    for c in conds:
        lines.append(f"| {c} | " + " | ".join(cell(by[m, c]) if (m, c) in by else "-" for m in methods) + " |")
    record = record_keys(rows)
    told = f", the means of the task's record ({', '.join(record)})" if record else ""
    return ("\n".join(lines) + f"\n\nCells: successes/trials, mean final distance, mean peak force{told}, "
            "safety stops (trials ended by the runtime's bounds or the simulator's guards).\n")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m parl.report.transfer_table", description=__doc__.split("\n\n")[0])
    ap.add_argument("sources", nargs="+", help="NAME=DIR (one method's transfer output) or a sweep dir")
    ap.add_argument("--out", type=Path, required=True, help="directory for transfer_table.csv and .md")
    a = ap.parse_args(argv)
    try:
        rows = [r for m, d in sources(a.sources).items() for r in method_rows(m, d)]
    except TransferTableError as e:
        print(f"parl.report.transfer_table: {e}", file=sys.stderr)
        return 2
    a.out.mkdir(parents=True, exist_ok=True)
    with open(a.out / "transfer_table.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS + record_keys(rows))
        w.writeheader()
        w.writerows(rows)
    md = markdown(rows)
    (a.out / "transfer_table.md").write_text(md)
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
