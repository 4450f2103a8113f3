"""scripts/confirmatory.sh's queue, with a stand-in for python that records each run instead of
training: every run of the chosen stages once, in list order, on LANES lanes at once; a failed or
stopped run ends the queue without starting another, and the script exits with its status."""
import os
import re
import signal
import subprocess
import time

import pytest
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# Records "<start|end> <args>" per run; a run whose args contain $FAIL exits 3 at once, the others
# take $RUN_S seconds (SIGTERM: exit 143, as parl.main's stopped multirun does; one whose args
# contain $SLOW_STOP takes 1 s to stop, as a run writing its checkpoint does).
FAKE_PY = """#!/usr/bin/env bash
case "$*" in *parl.main*) ;; *) exit 0 ;; esac
nap=
trap '[ -n "$nap" ] && kill $nap 2>/dev/null; [[ "$*" == *"${SLOW_STOP:-@}"* ]] && sleep 1; echo "stopped $*" >> "$LOG"; exit 143' TERM
echo "start $*" >> "$LOG"
if [ -n "${FAIL:-}" ] && [[ "$*" == *"$FAIL"* ]]; then echo "end $*" >> "$LOG"; exit 3; fi
sleep "$RUN_S" & nap=$!
wait $nap
echo "end $*" >> "$LOG"
"""


def queue(tmp_path, stages, wait=True, **env):
    py = tmp_path / "fakepy"
    py.write_text(FAKE_PY)
    py.chmod(0o755)
    log = tmp_path / "log"
    e = {**os.environ, "PY": str(py), "SW": str(tmp_path / "sweep"), "STAGES": stages, "LOG": str(log),
         "RUN_S": "0.3", **env}
    p = subprocess.Popen(["bash", str(ROOT / "scripts" / "confirmatory.sh")], cwd=tmp_path, env=e, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    if not wait:
        return p, log
    out, err = p.communicate(timeout=120)
    lines = log.read_text().splitlines() if log.exists() else []
    return p.returncode, out + err, lines


def test_every_run_once_in_order_on_two_lanes(tmp_path):
    rc, out, lines = queue(tmp_path, "vices_more apf_terminal", RUN_S="1.5")   # long enough to overlap on a loaded machine
    assert rc == 0, out
    started = [ln for ln in lines if ln.startswith("start ")]
    assert len(started) == 5 and "=== queue done" in out
    # the stages' runs, taken in list order (run k by whichever lane is free): VICES seeds 3-4,
    # then PA-RL with terminal success 0-2
    taken = dict(re.findall(r"=== lane \d, run (\d+): (.*) \(", out))
    assert [taken[str(k)] for k in range(1, 6)] == ["action=vices seed=3", "action=vices seed=4"] + [
        f"action=apf algo.success_value=terminal seed={s}" for s in range(3)]
    assert sorted(ln.split(f"hydra.sweep.dir={tmp_path / 'sweep'} ")[1] for ln in started) == sorted(taken.values())
    # each run is a one-job multirun of the confirmatory preset into the sweep dir
    assert all(f"-m parl.main -m experiment=confirmatory logger=csv progress=false hydra.sweep.dir={tmp_path / 'sweep'}"
               in ln for ln in started)
    # two at a time: the first two start before either ends
    assert lines[0].startswith("start ") and lines[1].startswith("start ")
    assert max(_concurrency(lines)) == 2


def _concurrency(lines):
    n, out = 0, []
    for ln in lines:
        n += 1 if ln.startswith("start ") else -1
        out.append(n)
    return out


def test_bounds_reach_the_run_as_one_word(tmp_path):
    (tmp_path / "action.reference_bounds=v").write_text("")   # what [v_max,l_max] would match as a glob
    rc, out, lines = queue(tmp_path, "vices_bounded", LANES="1")
    assert rc == 0, out
    assert sum("action=vices action.reference_bounds=[v_max,l_max] seed=" in ln for ln in lines if ln.startswith("start")) == 3


def test_a_failed_run_ends_the_queue_with_its_status(tmp_path):
    rc, out, lines = queue(tmp_path, "apf_terminal", FAIL="seed=1", RUN_S="1")
    assert rc == 3 and "ended with status 3: the queue stops" in out and "=== queue stopped" in out
    started = [ln.rsplit("seed=", 1)[1] for ln in lines if ln.startswith("start ")]
    assert sorted(started) == ["0", "1"]   # seed 0 finishes; seed 2 never starts (the two start in either order)


def two_runs_running(tmp_path, slow="seed=0"):
    """A queue of PA-RL's 3 terminal-success runs, returned once its two lanes have each started one.
    The run matching `slow` takes longer to stop: the queue must still wait for it."""
    p, log = queue(tmp_path, "apf_terminal", wait=False, RUN_S="30", SLOW_STOP=slow)
    t0 = time.time()
    while not (log.exists() and log.read_text().count("start ") == 2):
        assert time.time() - t0 < 60 and p.poll() is None
        time.sleep(0.05)
    return p, log


def assert_both_stopped(p, log):
    """The queue exits 143 having stopped both running runs and started no third."""
    out, err = p.communicate(timeout=60)
    lines = log.read_text().splitlines()
    assert p.returncode == 143 and "=== queue stopped" in out, out + err
    # the script exits only after both lanes have ended (their runs' checkpoints written)
    assert out.rstrip().splitlines()[-1].startswith("=== queue stopped") and out.count("ended with status 143") == 2, out
    assert sum(ln.startswith("stopped ") for ln in lines) == 2 and sum(ln.startswith("start ") for ln in lines) == 2


@pytest.mark.parametrize("slow", ["seed=0", "seed=1"])   # either lane's run the slower to stop
def test_sigterm_stops_the_running_runs_and_starts_no_other(tmp_path, slow):
    p, log = two_runs_running(tmp_path, slow)
    p.send_signal(signal.SIGTERM)
    assert_both_stopped(p, log)


def test_an_unknown_stage_is_refused(tmp_path):
    rc, out, lines = queue(tmp_path, "apf nope")
    assert rc == 2 and "unknown stage 'nope'; allowed: apf apf_workspace_only" in out and lines == []


def test_sigterm_to_the_lanes_reaches_their_runs(tmp_path):
    """`pkill -f confirmatory.sh` signals the lane subshells too: each passes it on to its run
    (which checkpoints) instead of dying and leaving the run to train on unattended."""
    p, log = two_runs_running(tmp_path)
    lanes = [int(x) for x in subprocess.run(["pgrep", "-P", str(p.pid), "-x", "bash"], capture_output=True,
                                            text=True).stdout.split()]
    assert len(lanes) == 2
    for pid in lanes:
        os.kill(pid, signal.SIGTERM)
    assert_both_stopped(p, log)


def test_the_task_stages_take_seed_0_of_both_tasks_first(tmp_path):
    """Issue #46's runs: seed 0 (each method's learning curve) on both new tasks before seeds 1-2."""
    rc, out, lines = queue(tmp_path, "tasks_vices", LANES="1", RUN_S="0")
    assert rc == 0, out
    taken = [t for _, t in sorted((int(k), t) for k, t in re.findall(r"=== lane \d, run (\d+): (.*) \(", out))]
    assert taken == [f"task={t} action=vices seed={s}" for s in range(3) for t in ("surface_following", "peg_in_hole_tight")]


def test_the_per_task_stages_split_the_tasks_runs_and_name_the_recheck_apart(tmp_path):
    """Two queues side by side take disjoint runs: surface following's (PA-RL's re-run on the
    contact rule under a dir name of its own, then VICES) and the tight peg's."""
    rc, out, _ = queue(tmp_path, "tasks_apf_surface_recheck tasks_vices_surface tasks_vices_tight", LANES="1", RUN_S="0")
    assert rc == 0, out
    taken = [t for _, t in sorted((int(k), t) for k, t in re.findall(r"=== lane \d, run (\d+): (.*) \(", out))]
    assert taken == (["task=surface_following action=apf env.task.contact_zone=0.01 seed=0"]
                     + [f"task=surface_following action=vices seed={s}" for s in range(3)]
                     + [f"task=peg_in_hole_tight action=vices seed={s}" for s in range(3)])


def test_the_surface_path_stages_name_the_approach_rule_in_every_run(tmp_path):
    """The approach_until=path runs carry the override (their own run dirs, apart from the runs
    on the "touch" rule): PA-RL's six (absorbing and terminal per seed) before VICES's three."""
    rc, out, _ = queue(tmp_path, "tasks_apf_surface_path tasks_vices_surface_path", LANES="1", RUN_S="0")
    assert rc == 0, out
    taken = [t for _, t in sorted((int(k), t) for k, t in re.findall(r"=== lane \d, run (\d+): (.*) \(", out))]
    rule = "task=surface_following action={} env.task.approach_until=path"
    assert taken == ([f"{rule.format('apf')}{extra} seed={s}" for s in range(3) for extra in ("", " algo.success_value=terminal")]
                     + [f"{rule.format('vices')} seed={s}" for s in range(3)])


def test_the_surface_bounded_stage_routes_vices_through_the_bounded_reference(tmp_path):
    """VICES on surface following through PA-RL's bounded reference: the override in every run
    (run dirs of their own, apart from VICES on its own bounds), seeds 0-2 in order."""
    rc, out, _ = queue(tmp_path, "tasks_vices_surface_bounded", LANES="1", RUN_S="0")
    assert rc == 0, out
    taken = [t for _, t in sorted((int(k), t) for k, t in re.findall(r"=== lane \d, run (\d+): (.*) \(", out))]
    assert taken == [f"task=surface_following action=vices action.reference_bounds=[v_max,l_max] seed={s}"
                     for s in range(3)]


def test_the_surface_rest_stage_puts_the_bounded_seed_0_before_vices_own_seeds(tmp_path):
    """What surface following's VICES runs still need: the bounded reference's seed 0, then
    VICES's own seeds 1-2 (on the path rule's dir names, beside its finished seed 0), then the
    bounded seeds 1-2."""
    rc, out, _ = queue(tmp_path, "tasks_vices_surface_rest", LANES="1", RUN_S="0")
    assert rc == 0, out
    taken = [t for _, t in sorted((int(k), t) for k, t in re.findall(r"=== lane \d, run (\d+): (.*) \(", out))]
    bounded = "task=surface_following action=vices action.reference_bounds=[v_max,l_max] seed={}"
    own = "task=surface_following action=vices env.task.approach_until=path seed={}"
    assert taken == [bounded.format(0), own.format(1), own.format(2), bounded.format(1), bounded.format(2)]
