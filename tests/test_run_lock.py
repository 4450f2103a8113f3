"""One training process per run dir (parl.training.run_lock): a second process is refused with a
message naming the holder and touches nothing; the lock goes with its process, however it ends."""
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from parl.training.run_lock import RunDirBusy, RunDirLock

REPO = Path(__file__).resolve().parents[1]


def test_second_holder_is_refused_until_the_first_lets_go(tmp_path):
    with RunDirLock(tmp_path / "run"):
        with pytest.raises(RunDirBusy, match=f"pid {os.getpid()} on "):
            with RunDirLock(tmp_path / "run"):
                pass
    with RunDirLock(tmp_path / "run"):      # released on exit
        pass


def test_a_killed_holder_leaves_no_stale_lock(tmp_path):
    code = ("import sys, time; from parl.training.run_lock import RunDirLock\n"
            f"l = RunDirLock({str(tmp_path)!r}).__enter__(); print('held', flush=True); time.sleep(60)")
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True, cwd=REPO)
    try:
        assert p.stdout.readline().strip() == "held"
        with pytest.raises(RunDirBusy, match=f"pid {p.pid} on "):
            RunDirLock(tmp_path).__enter__()
    finally:
        p.send_signal(signal.SIGKILL)
        p.wait(timeout=30)
    with RunDirLock(tmp_path):
        pass


def test_parl_main_skips_a_run_dir_another_process_trains(tmp_path):
    run = tmp_path / "run"
    with RunDirLock(run):
        p = subprocess.run([sys.executable, "-m", "parl.main", "action=tcp_vel", "experiment=smoke",
                            f"hydra.run.dir={run}"], capture_output=True, text=True, timeout=240, cwd=REPO)
    assert p.returncode == 0, p.stderr[-2000:]
    assert "trained by another process" in p.stderr and "skipped" in p.stderr, p.stderr[-2000:]
    assert not (run / "train.csv").exists() and not (run / "config.yaml").exists()
