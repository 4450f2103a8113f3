"""Fault injection, the small version (issue #34, item 6; the long one is
scripts/fault_injection.py, its counts in docs/reliability.md): a disk that fills up while a
checkpoint or a CSV row is written, and SIGKILLs at random points of CLI attempts with torn
checkpoints and CSVs; after each, rerunning ends with exactly an uninterrupted run's rows."""
from __future__ import annotations

import errno
import importlib.util
import sys
from pathlib import Path

import pytest

from parl.config import compose
from parl.training import checkpoint as ckpt
from parl.training import csv_rows
from parl.training import loop

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("fault_injection", ROOT / "scripts" / "fault_injection.py")
fi = importlib.util.module_from_spec(spec)
sys.modules["fault_injection"] = fi
spec.loader.exec_module(fi)


def outputs(run: Path):
    return fi.rows(run / "eval.csv"), fi.no_wall(fi.rows(run / "train.csv"))


@pytest.fixture(scope="module")
def cfg():
    return compose(fi.COMMON)


@pytest.fixture(scope="module")
def uninterrupted(cfg, tmp_path_factory):
    run = tmp_path_factory.mktemp("faults") / "ref"
    loop.train(cfg, run)
    return outputs(run)


def test_a_full_disk_during_a_checkpoint_write_loses_nothing(cfg, uninterrupted, tmp_path, monkeypatch):
    run = tmp_path / "full"
    real_save, calls = ckpt.torch.save, []

    def save(obj, f, *a, **kw):
        calls.append(1)
        if len(calls) == 4:      # the 4th file written (a checkpoint or best.pt): half of it, then ENOSPC
            f.write(b"PK\x03\x04" + b"\0" * 100)
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_save(obj, f, *a, **kw)

    monkeypatch.setattr(ckpt.torch, "save", save)
    with pytest.raises(OSError, match="No space left"):
        loop.train(cfg, run)
    monkeypatch.setattr(ckpt.torch, "save", real_save)
    assert (run / "checkpoint.pt").is_file()        # the previous one, intact
    loop.train(cfg, run)
    assert outputs(run) == uninterrupted


def test_a_full_disk_during_a_csv_row_loses_nothing(cfg, uninterrupted, tmp_path, monkeypatch):
    run = tmp_path / "full_csv"
    real_write, calls = csv_rows.RowWriter.write, []

    def write(self, rows):
        calls.append(1)
        if self.path.name == "train.csv" and len(calls) == 5:
            self._f.write("1234,5")             # a torn row, then the disk is full
            self._f.flush()
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_write(self, rows)

    monkeypatch.setattr(csv_rows.RowWriter, "write", write)
    with pytest.raises(OSError, match="No space left"):
        loop.train(cfg, run)
    monkeypatch.setattr(csv_rows.RowWriter, "write", real_write)
    loop.train(cfg, run)
    assert outputs(run) == uninterrupted


@pytest.mark.long
def test_random_sigkills_and_torn_files_then_rerun_give_the_uninterrupted_rows(tmp_path, capsys):
    assert fi.main(["--trials", "1", "--seed", "3", "--out", str(tmp_path)]) == 0
    import json
    counts = json.loads(capsys.readouterr().out)
    assert counts["trials"] == 1 and not counts["mismatches"] and sum(counts["faults"].values()) >= 1
    assert counts["rows_compared"] == counts["reference_rows"]["eval"] + counts["reference_rows"]["train"]
