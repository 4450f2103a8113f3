#!/usr/bin/env bash
# The confirmatory comparison of issue #33, as one resumable queue: rerun the same command after an
# interruption (or in the next sitting); finished runs are skipped, unfinished ones continue from
# their checkpoint (README, "Sweeps"). Ordered by information per CPU-hour (PA-RL runs take
# minutes, a baseline run ~1.5-2 h on this machine). Run from the repository root:
#   nohup bash scripts/confirmatory.sh > outputs/confirmatory.log 2>&1 &
# STAGES (default: all, in order) picks stages by name, e.g. STAGES="apf apf_workspace_only".
# Every run is experiment=confirmatory (equal simulated time, the paper's learning rates) in fp32;
# the held-out evaluation runs afterwards on the runs' candidates/ (parl.replay.heldout).
#
# The runs go through LANES (default 2, one per core) that each take the next run of the list not
# taken yet: a stage of 3 seeds on 2 joblib workers left one core idle while its third run
# trained alone. Each run is a one-job multirun into the same sweep dir, so its run dir has the
# name the multi-seed sweep gives it (e.g. action=vices,experiment=confirmatory,seed=2).
# A run that fails or is stopped (SIGTERM to the script or to a run: it checkpoints) ends the
# queue: no lane starts another run, and the script exits with that run's status (143 for SIGTERM).
set -euo pipefail
PY=${PY:-.venv/bin/python}
SW=${SW:-outputs/multirun/confirmatory}
LANES=${LANES:-2}
export OMP_NUM_THREADS=1
common=(-m experiment=confirmatory logger=csv progress=false hydra.sweep.dir=$SW)
# Checkpoints this queue wrote before parl stored data only (its first sitting) are converted once:
# they are this machine's own files. Files that already load as data are left alone.
# One process for all run dirs (each file is read once; one torch import).
convert_old() { $PY -m parl.training.convert_checkpoint "$SW"/*/ --yes >/dev/null 2>&1 || true; }
compgen -G "$SW/*/checkpoint.pt" >/dev/null && convert_old

seeds() { local n=$1; shift; for s in $(seq 0 $((n - 1))); do echo "$* seed=$s"; done; }
stage_apf()                { seeds 10 action=apf; }
stage_apf_workspace_only() { seeds 3 action=apf 'action.reference_bounds=[]'; }
stage_apf_terminal()       { seeds 3 action=apf algo.success_value=terminal; }
stage_vices()              { seeds 3 action=vices; }
stage_vices_bounded()      { seeds 3 action=vices 'action.reference_bounds=[v_max,l_max]'; }
stage_vices_terminal()     { seeds 3 action=vices algo.success_value=terminal; }
stage_baselines()          { seeds 3 action=tcp_vel; seeds 3 action=tcp_pose; }
stage_tcp_pose_bounded()   { seeds 3 action=tcp_pose 'action.reference_bounds=[v_max,l_max]'; }
stage_vices_more()         { echo "action=vices seed=3"; echo "action=vices seed=4"; }

ALL="apf apf_workspace_only apf_terminal vices vices_bounded vices_terminal baselines tcp_pose_bounded vices_more"
queue=$(mktemp -d "${TMPDIR:-/tmp}/parl-queue.XXXXXX")
trap 'rm -rf "$queue"' EXIT
for s in ${STAGES:-$ALL}; do
    declare -F "stage_$s" >/dev/null || { echo "confirmatory.sh: unknown stage '$s'; allowed: $ALL" >&2; exit 2; }
    "stage_$s"
done > "$queue/runs"
mkdir "$queue/taken"
echo "=== queue: $(wc -l < "$queue/runs") runs on $LANES lanes ($(date -u +%FT%TZ))"

# One lane: claims the next untaken run (mkdir is atomic), runs it, until the list ends or a run
# has failed or been stopped anywhere (the file $queue/stop holds its status). A SIGTERM/SIGINT to
# the lane itself (e.g. `pkill -f confirmatory.sh`, which reaches the lanes too) stops the queue
# and is passed on to its run, which checkpoints: the run waits in the background because bash
# defers a trap until a foreground command ends, and a lane killed outright would orphan its run.
lane() {
    local k=0 line rc words child=
    trap '[ -e "$queue/stop" ] || echo 143 > "$queue/stop"; [ -z "$child" ] || kill -TERM "$child" 2>/dev/null' TERM INT
    while IFS= read -r line; do
        k=$((k + 1))
        [ -e "$queue/stop" ] && return 0
        mkdir "$queue/taken/$k" 2>/dev/null || continue
        echo "=== lane $1, run $k: $line ($(date -u +%FT%TZ))"
        read -ra words <<< "$line"   # plain words, no globbing ([v_max,l_max] is no pattern here)
        $PY -m parl.main "${common[@]}" "${words[@]}" & child=$!
        rc=0; wait "$child" || rc=$?
        # a trapped signal ends `wait` early (status 128+n) while the run checkpoints: wait again
        while kill -0 "$child" 2>/dev/null; do rc=0; wait "$child" || rc=$?; done
        child=
        if [ "$rc" -ne 0 ]; then
            echo "=== lane $1, run $k ended with status $rc: the queue stops ($(date -u +%FT%TZ))"
            [ -e "$queue/stop" ] || echo "$rc" > "$queue/stop"
            return 0
        fi
    done < "$queue/runs"
}

pids=()
stop_all() {   # each lane's trap marks the queue stopped and passes the signal on to its run
    for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
}
trap stop_all TERM INT
for i in $(seq 1 "$LANES"); do lane "$i" & pids+=($!); done
for p in "${pids[@]}"; do while kill -0 "$p" 2>/dev/null; do wait "$p" || true; done; done
if [ -e "$queue/stop" ]; then
    rc=$(cat "$queue/stop")
    echo "=== queue stopped ($(date -u +%FT%TZ)): rerun the same command to continue"
    exit "$rc"
fi
echo "=== queue done ($(date -u +%FT%TZ))"
