#!/usr/bin/env bash
# The confirmatory comparison's evidence and page (issue #33), from whatever runs of
# scripts/confirmatory.sh have finished: (1) the held-out evaluation of each finished run (skips
# runs that have one), with the exports of its selected and last policies; (2) the small files,
# held-out rows and policies copied into docs/results/confirmatory/runs/ (named by condition);
# (3) the page docs/results/confirmatory/README.md, built from the committed copies alone, with the
# equal-time sweep's runs as the reference for the learner-values row. Rerun after more runs end.
#   bash scripts/confirmatory_report.sh
set -euo pipefail
PY=${PY:-.venv/bin/python}
SW=${SW:-outputs/multirun/confirmatory}
DEST=${DEST:-docs/results/confirmatory}
export OMP_NUM_THREADS=1
$PY -m parl.replay.heldout "$SW"
finished=$(for d in "$SW"/*/; do if grep -qs '"finished": true' "$d/summary.json"; then echo "${d%/}"; fi; done)
$PY -m parl.report.snapshot $finished --out "$DEST/runs" --by-condition   # finished runs only
# one run carries its best checkpoint's evaluation trajectories (~2 MB), for the notebooks' trajectory cells
$PY -m parl.report.snapshot "$SW/action=apf,experiment=confirmatory,seed=0" --out "$DEST/runs" --by-condition --trajectories
cpu=$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)
$PY -m parl.report.heldout "$DEST/runs" --reference docs/results/equal_time/runs --out "$DEST" \
    --cpu "$cpu, $(getconf _NPROCESSORS_ONLN) cores"
