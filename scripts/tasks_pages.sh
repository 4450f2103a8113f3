#!/usr/bin/env bash
# Issue #46's pages from the committed runs (no evaluation: the runs' held-out records are read as
# committed): each new task's held-out page, then the cross-task page against the paper's peg.
#   bash scripts/tasks_pages.sh            # writes docs/results/tasks/
# OUT=DIR writes the pages there instead (tests/test_cross_task_report.py rebuilds them so).
set -euo pipefail
PY=${PY:-.venv/bin/python}
R=docs/results
OUT=${OUT:-$R/tasks}
CPU=${CPU:-"AMD EPYC, 2 cores"}
export OMP_NUM_THREADS=1
for t in surface_following peg_in_hole_tight; do
    $PY -m parl.report.heldout "$R/tasks/$t/runs" --out "$OUT/$t" --cpu "$CPU"
done
$PY -m parl.report.cross_task "$R/confirmatory/runs" "$R/tasks/surface_following/runs" \
    "peg_in_hole_tight=$R/tasks/peg_in_hole_tight/runs" --out "$OUT" --cpu "$CPU"
