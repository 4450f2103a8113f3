"""Append-only CSV files whose rows survive a kill: each row is flushed as it is written, and on
resume the file is cut back to the row count stored in the checkpoint (rows after it are
regenerated identically, so none is lost and none duplicated)."""
from __future__ import annotations

import csv
import os
from pathlib import Path

from parl.training.disk import DiskWriteError, describe, is_disk_error, write_atomic


class RowWriter:
    def __init__(self, path: Path, columns: list[str]):
        self.path = Path(path)
        self.columns = columns
        new = not self.path.exists() or self.path.stat().st_size == 0
        if not new:
            # Continue a file in its own header's columns: a run started before a column was added
            # (e.g. eval.csv's sim_error) keeps one schema per file; newer fields are dropped.
            with open(self.path, newline="") as f:
                columns = next(csv.reader(f))
            self.columns = columns
        self._f = open(self.path, "a", newline="")
        self._w = csv.DictWriter(self._f, fieldnames=columns, extrasaction="ignore")
        if new:
            self._w.writeheader()
            self._f.flush()
        self.rows = count_rows(self.path)

    def write(self, rows: list[dict]) -> None:
        try:
            for r in rows:
                self._w.writerow(r)
            self._f.flush()
            os.fsync(self._f.fileno())
        except OSError as e:   # a torn last row is cut on resume (truncate_rows): name the file and the disk
            if not is_disk_error(e):
                raise
            raise DiskWriteError(e.errno, describe(e, self.path)) from None
        self.rows += len(rows)

    def close(self) -> None:
        self._f.close()


def count_rows(path: Path) -> int:
    path = Path(path)
    if not path.exists():
        return 0
    with open(path, newline="") as f:
        n = sum(1 for _ in csv.reader(f))
    return max(0, n - 1)


def truncate_rows(path: Path, keep: int) -> None:
    """Keep the header and the first `keep` rows (drops a torn last line, too)."""
    path = Path(path)
    if not path.exists():
        return
    with open(path, newline="") as f:
        lines = list(csv.reader(f))
    write_atomic(path, lambda f: csv.writer(f).writerows(lines[: keep + 1]), mode="w")
