#!/usr/bin/env bash
# The confirmatory comparison of issue #33, as one resumable queue: rerun the same command after an
# interruption (or in the next sitting); finished runs are skipped, unfinished ones continue from
# their checkpoint (README, "Sweeps"). Ordered by information per CPU-hour (PA-RL runs take
# minutes, a baseline run ~1.5-2 h on this machine). Run from the repository root:
#   nohup bash scripts/confirmatory.sh > outputs/confirmatory.log 2>&1 &
# STAGES (default: $TODO below, in order) picks stages by name, e.g. STAGES="apf apf_workspace_only".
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

seeds() { local a=$1 b=$2; shift 2; for s in $(seq "$a" "$b"); do echo "$* seed=$s"; done; }
# issue #33 (finished, committed under docs/results/confirmatory/runs)
stage_apf()                { seeds 0 9 action=apf; }
stage_apf_workspace_only() { seeds 0 2 action=apf 'action.reference_bounds=[]'; }
stage_apf_terminal()       { seeds 0 2 action=apf algo.success_value=terminal; }
stage_vices()              { seeds 0 2 action=vices; }
stage_vices_bounded()      { seeds 0 2 action=vices 'action.reference_bounds=[v_max,l_max]'; }
stage_vices_terminal()     { seeds 0 2 action=vices algo.success_value=terminal; }
# issue #45, stages a-e (the seeds each claim needs), with issue #46's learning curves (seed 0 at
# the full 5x10^6 physics steps, evaluated every 2.5x10^5) where that issue places them
stage_apf_terminal_more()  { seeds 3 9 action=apf algo.success_value=terminal; }                  # a
stage_apf_workspace_only_more() { seeds 3 4 action=apf 'action.reference_bounds=[]'; }            # a
stage_apf_recheck()        { echo "action=apf seed=0"; }   # a: PA-RL seed 0 again on this commit, against its committed eval.csv
stage_curves_apf()         { for t in surface_following peg_in_hole_tight; do echo "task=$t action=apf seed=0"; done; }
stage_vices_terminal_more() { seeds 3 5 action=vices algo.success_value=terminal; }               # b
stage_baselines()          { seeds 0 2 action=tcp_vel; seeds 0 2 action=tcp_pose; }               # c (paper lr 3e-4)
stage_curves_vices()       { for t in surface_following peg_in_hole_tight; do echo "task=$t action=vices seed=0"; done; }
# d: PA-RL's field decided every 16 ms. The learner values that count decisions are the 62.5 Hz
# methods' (a discount of 0.6 per 16 ms would look 40 ms ahead; the buffer, warm-up and batch are
# counted in decisions); the field, its bounds, observation and PA-RL's learning rate stay PA-RL's.
stage_apf_decided_62hz()   { seeds 0 2 action=apf action.decision_period=0.016 algo.gamma=0.995 algo.buffer_size=200000 \
                                 algo.warmup_decisions=30000 algo.frames_per_batch=16; }
stage_vices_more()         { seeds 3 4 action=vices; }                                             # e
stage_vices_bounded_more() { seeds 3 4 action=vices 'action.reference_bounds=[v_max,l_max]'; }    # e
stage_tcp_pose_bounded()   { seeds 0 2 action=tcp_pose 'action.reference_bounds=[v_max,l_max]'; } # e
# issue #46: the comparison on the two new tasks at the learning curves' budget (5x10^6 physics
# steps, equal_time's: seed 0 of each method is its curve), seed 0 of both tasks first. On this
# commit's surface-following target (env.task.target_from=estimate, what a robot computes);
# curves_apf above ran on the older rule (true_path) for surface following.
on_tasks() { local s t; for s in $(seq "$1" "$2"); do for t in surface_following peg_in_hole_tight; do
    echo "task=$t ${*:3} seed=$s"; done; done; }
stage_tasks_apf()          { on_tasks 0 2 action=apf; }
stage_tasks_apf_terminal() { on_tasks 0 2 action=apf algo.success_value=terminal; }   # the success reading
stage_tasks_vices()        { on_tasks 0 2 action=vices; }
# the same per task, for two queues side by side; surface following's on the contact rule of
# task.contact_zone (a force reading counts within 10 mm of the estimated surface: VICES's probe
# read its own inertia as a touch at the workspace wall), with PA-RL seed 0 re-run on that rule
# (its own dir name: the override) against its committed eval.csv, which ran without the zone
stage_tasks_apf_surface_recheck() { echo "task=surface_following action=apf env.task.contact_zone=0.01 seed=0"; }
stage_tasks_vices_surface() { seeds 0 2 task=surface_following action=vices; }
stage_tasks_vices_tight()  { seeds 0 2 task=peg_in_hole_tight action=vices; }
stage_tasks_tcp_pose()     { on_tasks 0 2 action=tcp_pose; }
# surface following with the approach potential shaped until the first progress on the path
# (env.task.approach_until=path): on "touch" VICES landed beside the path, which already paid the
# whole approach reward. PA-RL's six runs first (minutes each: does the rule change PA-RL?), then VICES.
stage_tasks_apf_surface_path() { local s; for s in 0 1 2; do echo "task=surface_following action=apf env.task.approach_until=path seed=$s"
    echo "task=surface_following action=apf env.task.approach_until=path algo.success_value=terminal seed=$s"; done; }
stage_tasks_vices_surface_path() { seeds 0 2 task=surface_following action=vices env.task.approach_until=path; }
# VICES through PA-RL's bounded reference on surface following (as stage vices_bounded on the peg):
# on its own bounds VICES chased the target below the plate until the force abort (its reference
# sinks without a lead bound); K * l_max caps the press at 9 N, inside the band.
stage_tasks_vices_surface_bounded() { seeds 0 2 task=surface_following action=vices 'action.reference_bounds=[v_max,l_max]'; }
# what surface following's VICES runs still need, in order: the bounded reference's seed 0 (is the
# bound what VICES lacked?), VICES's own seeds 1-2 (the comparison's three), then the bounded seeds 1-2
# (sed, not head: head closes the pipe early, and under pipefail the SIGPIPE stops the queue)
stage_tasks_vices_surface_rest() { stage_tasks_vices_surface_bounded | sed -n 1p; stage_tasks_vices_surface_path | tail -n 2
    stage_tasks_vices_surface_bounded | tail -n 2; }

ALL="apf apf_workspace_only apf_terminal vices vices_bounded vices_terminal apf_terminal_more apf_workspace_only_more
apf_recheck curves_apf vices_terminal_more baselines curves_vices apf_decided_62hz vices_more vices_bounded_more tcp_pose_bounded
tasks_apf tasks_apf_terminal tasks_vices tasks_apf_surface_recheck tasks_vices_surface tasks_vices_tight tasks_tcp_pose
tasks_apf_surface_path tasks_vices_surface_path tasks_vices_surface_bounded tasks_vices_surface_rest"
ALL=$(echo $ALL)
# the default: what is still to run, in the order of most information per CPU-hour
TODO="tasks_vices_tight tasks_vices_surface_rest tasks_tcp_pose apf_decided_62hz vices_more
vices_bounded_more tcp_pose_bounded"
queue=$(mktemp -d "${TMPDIR:-/tmp}/parl-queue.XXXXXX")
trap 'rm -rf "$queue"' EXIT
for s in ${STAGES:-$TODO}; do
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
    # (its own loop variable: the handler runs inside the wait loop below, and a shared `p` would
    # leave that loop waiting on the last lane only, exiting while an earlier lane still stops)
    local lane_pid
    for lane_pid in "${pids[@]}"; do kill -TERM "$lane_pid" 2>/dev/null || true; done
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
