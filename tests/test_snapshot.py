"""parl.report.snapshot: the small files of a sweep's runs, copied for committing."""
from __future__ import annotations

from parl.report import snapshot, status


def test_snapshot_copies_the_small_files_only_and_reads_as_a_sweep(real_sweep, tmp_path, capsys):
    out = tmp_path / "snap"
    assert snapshot.main([str(real_sweep), "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["tcp_vel_s1", "tcp_vel_s2"]
    for run in out.iterdir():
        assert sorted(p.name for p in run.iterdir()) == sorted(snapshot.SMALL_FILES)
        src = next(d for d in real_sweep.iterdir() if d.is_dir() and d.name.endswith(f"seed={run.name[-1]}"))
        assert (run / "eval.csv").read_bytes() == (src / "eval.csv").read_bytes()
        st = status.run_status(run)
        assert st.finished and not st.problems
    # the same names from two places: refused, nothing overwritten
    assert snapshot.main([str(real_sweep), str(out), "--out", str(tmp_path / "again")]) == 2
    assert "tcp_vel_s1" in capsys.readouterr().err
