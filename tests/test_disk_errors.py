"""The disk a run writes to (#47 item 7): a dir that cannot take a run (read-only, no permission,
nearly full) is refused before Hydra creates anything (exit 2, one line); a write the disk stops
during the run (full, read-only; torch's "unexpected pos") ends the run with one line naming the
file and the file system (exit 1), no traceback, and the rerun of the same command finishes.

The CLI cases inject the fault with a sitecustomize module on PYTHONPATH (the patch lives only in
the child process): os.statvfs reporting a read-only or full file system, np.savez_compressed or
torch.save failing as a full disk does."""
from __future__ import annotations

import errno
import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

from parl.training import disk

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ["experiment=smoke", "action=tcp_vel", "progress=false"]

_spec = importlib.util.spec_from_file_location("reliability_suite", ROOT / "scripts" / "reliability_suite.py")
_suite = sys.modules.setdefault("reliability_suite", importlib.util.module_from_spec(_spec))
if not hasattr(_suite, "DISK_FAULTS"):
    _spec.loader.exec_module(_suite)
SITECUSTOMIZE = _suite.DISK_FAULTS   # the disk faults, injected into a child process


def cli(tmp_path, fault, *args):
    site = tmp_path / "site"
    site.mkdir(exist_ok=True)
    (site / "sitecustomize.py").write_text(SITECUSTOMIZE)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(site), str(ROOT)]), "OMP_NUM_THREADS": "1",
           "PARL_DISK_FAULT": fault}
    return subprocess.run([sys.executable, "-m", "parl.main", *SMOKE, *args], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=300)


def test_check_writable_names_what_stops_a_run(tmp_path, monkeypatch):
    assert disk.check_writable(tmp_path / "a" / "b") is None           # created under tmp_path
    f = tmp_path / "file"
    f.write_text("x")
    assert "is a file, not a dir" in disk.check_writable(f / "run")
    real = os.statvfs

    class Full:
        def __init__(self, st):
            self.f_flag, self.f_frsize, self.f_blocks, self.f_bavail = st.f_flag, 4096, 1000, 10
    monkeypatch.setattr(os, "statvfs", lambda p: Full(real(p)))
    msg = disk.check_writable(tmp_path / "run")
    assert "0.0 MB free" in msg and "at least 16 MB" in msg
    monkeypatch.setattr(disk.os, "access", lambda p, m: False)
    monkeypatch.setattr(os, "statvfs", real)
    assert "no permission to write" in disk.check_writable(tmp_path / "run")


def test_write_atomic_removes_its_half_file_and_names_the_target(tmp_path):
    target = tmp_path / "x.npz"
    target.write_bytes(b"old")

    def fill(f):
        f.write(b"half")
        raise OSError(errno.ENOSPC, "No space left on device")
    with pytest.raises(disk.DiskWriteError, match=rf"cannot write {target}: No space left on device \(.* MB free"):
        disk.write_atomic(target, fill)
    assert target.read_bytes() == b"old" and not (tmp_path / "x.npz.tmp").exists()
    with pytest.raises(ValueError, match="not the disk"):      # other errors pass through as they are
        disk.write_atomic(target, lambda f: (_ for _ in ()).throw(ValueError("not the disk")))


@pytest.mark.parametrize("fault,says", [("readonly", "read-only file system"), ("full", "MB free; a run needs")])
def test_a_dir_that_cannot_take_a_run_is_refused_before_hydra_writes(tmp_path, fault, says):
    run = tmp_path / "out" / "run"
    p = cli(tmp_path, fault, f"hydra.run.dir={run}")
    assert p.returncode == 2 and "Traceback" not in p.stderr, p.stderr[-2000:]
    assert p.stderr.strip().splitlines() == [p.stderr.strip()] and says in p.stderr and "cannot write the run" in p.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("fault,file,why", [
    ("npz", "trajectories/eval_", "No space left on device"),
    pytest.param("torch_short_write", ".pt", "the write stopped short", marks=pytest.mark.long)])
def test_a_write_the_disk_stops_ends_the_run_in_one_line_and_the_rerun_finishes(tmp_path, fault, file, why):
    run = tmp_path / "run"
    p = cli(tmp_path, fault, f"hydra.run.dir={run}")
    assert p.returncode == 1 and "Traceback" not in p.stderr, p.stderr[-3000:]
    (line,) = [ln for ln in p.stderr.splitlines() if ln.startswith("parl: the run stopped")]
    assert f"cannot write {run}/" in line and file in line and why in line and "MB free of" in line
    assert "rerun the same command" in line
    assert not list(run.rglob("*.tmp"))                                   # no half file left behind
    p = cli(tmp_path, "", f"hydra.run.dir={run}")
    assert p.returncode == 0 and "parl: done" in p.stdout + p.stderr, p.stderr[-3000:]
