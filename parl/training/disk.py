"""The disk a run writes to: refused before the run when it cannot take the run's files, and a
write that fails during the run (full, read-only, no permission) named in one line with the file
system's state, never as a raw traceback or torch's "unexpected pos".

A run's files are written atomically (checkpoints: parl.training.checkpoint.save_atomic) or row by
row with fsync (parl.training.csv_rows), so a failed write loses nothing before the last
checkpoint: the message says to free space (or fix the dir) and rerun the same command.
"""
from __future__ import annotations

import errno
import os
from pathlib import Path

# Errors that say the disk (not parl) stopped the write.
DISK_ERRNOS = {errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES, errno.EPERM, errno.EFBIG}
# Free space a run dir's file system must have at the start: a smoke run writes ~1 MB, a
# paper-scale run's checkpoint (its replay buffer) some hundreds of MB; below this nothing can run.
MIN_FREE_BYTES = 16 * 2**20


class DiskWriteError(OSError):
    """A write of the run failed because of its file system; str() is the one-line message."""

    def __str__(self) -> str:
        return str(self.strerror)


def write_atomic(path, write, mode: str = "wb", before_replace=None) -> None:
    """write(file) into <path>.tmp, fsync, then rename it over `path`: a kill or a full disk leaves
    the old file or the new one, never a torn one. A write the disk stops removes the .tmp (its
    space back) and raises DiskWriteError naming `path`. before_replace(): called between the fsync
    and the rename (save_atomic keeps the old checkpoint there)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    try:
        with open(tmp, mode, **({} if "b" in mode else {"newline": ""})) as f:   # text as written
            write(f)
            f.flush()
            os.fsync(f.fileno())
        if before_replace is not None:
            before_replace()
    except (OSError, RuntimeError) as e:
        if not is_disk_error(e):
            raise
        tmp.unlink(missing_ok=True)
        raise DiskWriteError(getattr(e, "errno", None) or errno.EIO, describe(e, path)) from None
    os.replace(tmp, path)


def existing_ancestor(path) -> Path:
    """`path` itself or its nearest ancestor that exists (what a new run dir is created under)."""
    p = Path(path).absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def file_system_state(path) -> str:
    """'read-only file system', or 'N MB free of M MB' on the file system holding `path`."""
    try:
        st = os.statvfs(existing_ancestor(path))
    except OSError:
        return "its file system does not say how much is free"
    if st.f_flag & os.ST_RDONLY:
        return "read-only file system"
    return f"{st.f_bavail * st.f_frsize / 2**20:,.1f} MB free of {st.f_blocks * st.f_frsize / 2**20:,.0f} MB"


def is_disk_error(e: BaseException) -> bool:
    """An OSError the disk raised, or torch's zip writer reporting a short write."""
    if isinstance(e, OSError):
        return isinstance(e, DiskWriteError) or e.errno in DISK_ERRNOS
    text = str(e)
    return isinstance(e, RuntimeError) and ("unexpected pos" in text or "PytorchStreamWriter failed" in text)


def describe(e: BaseException, path=None) -> str:
    """One line: the file, the reason, the file system's state."""
    where = path or getattr(e, "filename", None)
    reason = os.strerror(e.errno) if isinstance(e, OSError) and e.errno else "the write stopped short"
    if where is None:
        return f"a write failed: {reason}"
    return f"cannot write {where}: {reason} ({file_system_state(where)})"


def check_writable(target) -> str | None:
    """Why a run cannot be written under `target` (a run or sweep dir, maybe not created yet), or
    None: the nearest existing dir must be a writable dir on a writable file system with at least
    MIN_FREE_BYTES free."""
    base = existing_ancestor(target)
    if not base.is_dir():
        return f"{target}: {base} is a file, not a dir"
    try:
        st = os.statvfs(base)
    except OSError as e:
        return f"{target}: cannot inspect {base} ({e.strerror})"
    if st.f_flag & os.ST_RDONLY:
        return f"{target}: {base} is on a read-only file system; choose a writable hydra.run.dir / hydra.sweep.dir"
    if not os.access(base, os.W_OK | os.X_OK):
        return f"{target}: no permission to write in {base}; choose a writable hydra.run.dir / hydra.sweep.dir"
    free = st.f_bavail * st.f_frsize
    if free < MIN_FREE_BYTES:
        return (f"{target}: the file system holding {base} has {free / 2**20:,.1f} MB free; a run needs at least "
                f"{MIN_FREE_BYTES / 2**20:,.0f} MB (checkpoints, CSVs, trajectories): free space or choose another dir")
    return None
