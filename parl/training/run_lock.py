"""One training process per run dir. A resumable sweep continued twice at once (the same multirun
command in two shells, or a sweep step run by hand while a script is about to reach it) would
otherwise have two processes append to one train.csv and overwrite each other's checkpoint.pt.

`RunDirLock(run_dir)` holds an exclusive `flock` on run_dir/.lock for as long as the training
runs; the kernel drops it when the process ends, however it ends, so a killed run never leaves
a stale lock. The file records who holds it (pid, host, start time) for the message the second
process prints. Where flock is unavailable (no fcntl, or a file system that refuses locks) the
run goes on unlocked, with a warning: a missing lock must not stop a run that would work.
"""
from __future__ import annotations

import datetime as _dt
import os
import socket
import sys
from pathlib import Path

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None

LOCK_NAME = ".lock"


class RunDirBusy(RuntimeError):
    """Another live process trains this run dir."""


class RunDirLock:
    def __init__(self, run_dir):
        self.path = Path(run_dir) / LOCK_NAME
        self._f = None

    def __enter__(self):
        if fcntl is None:
            print(f"parl: warning: no fcntl on this platform; {self.path.parent} is not locked against a "
                  "second training process", file=sys.stderr)
            return self
        self.path.parent.mkdir(parents=True, exist_ok=True)
        f = open(self.path, "a+")
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            f.seek(0)
            holder = f.read().strip() or "unknown process"
            f.close()
            raise RunDirBusy(f"{self.path.parent}: trained by another process ({holder}); "
                             "not touched by this one") from None
        except OSError as e:   # e.g. ENOLCK on a file system without lock support
            f.close()
            print(f"parl: warning: cannot lock {self.path} ({e.strerror or e}); training without the "
                  "one-process-per-run-dir guard", file=sys.stderr)
            return self
        f.seek(0)
        f.truncate()
        f.write(f"pid {os.getpid()} on {socket.gethostname()}, since "
                f"{_dt.datetime.now(_dt.timezone.utc).strftime('%Y-%m-%d %H:%M:%S')} UTC\n")
        f.flush()
        self._f = f
        return self

    def __exit__(self, *exc):
        if self._f is not None:
            self._f.close()     # closing the file releases the flock
            self._f = None
        return False
