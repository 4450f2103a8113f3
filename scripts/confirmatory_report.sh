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
# PA-RL seed 0 of this sweep is the re-run on the queue's commit (stage apf_recheck): it goes to
# $DEST/recheck/, beside (never over) the committed runs/apf_s0 it is compared with
RECHECK="$SW/action=apf,experiment=confirmatory,seed=0"
# the peg page holds the peg's runs; issue #46's runs of other tasks (task=<name> in the job's dir
# name) go to docs/results/tasks/<name>/runs/ (a page compares methods on one task; its pages:
# scripts/tasks_pages.sh)
finished=$(for d in "$SW"/*/; do case "$d" in *task=*) continue;; esac
    if [ "${d%/}" != "$RECHECK" ] && grep -qs '"finished": true' "$d/summary.json"; then echo "${d%/}"; fi; done)
$PY -m parl.report.snapshot $finished --out "$DEST/runs" --by-condition   # finished runs only
for d in "$SW"/*task=*/; do
    [ -d "$d" ] && grep -qs '"finished": true' "$d/summary.json" || continue
    task=$(echo "$d" | sed 's/.*task=\([a-z_]*\).*/\1/')
    $PY -m parl.report.snapshot "${d%/}" --out "docs/results/tasks/$task/runs" --by-condition
done
if grep -qs '"finished": true' "$RECHECK/summary.json"; then
    $PY -m parl.report.snapshot "$RECHECK" --out "$DEST/recheck" --by-condition
    if cmp -s "$DEST/recheck/apf_s0/eval.csv" "$DEST/runs/apf_s0/eval.csv"; then
        echo "recheck: PA-RL seed 0's eval.csv on the queue's commit is identical to the committed one"
    else
        echo "recheck: PA-RL seed 0's eval.csv differs from the committed one: diff $DEST/recheck/apf_s0/eval.csv $DEST/runs/apf_s0/eval.csv"
    fi
fi
cpu=$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)
$PY -m parl.report.heldout "$DEST/runs" --reference docs/results/equal_time/runs --out "$DEST" \
    --cpu "$cpu, $(getconf _NPROCESSORS_ONLN) cores"
