"""parl.report.transfer_table rebuilds the committed equal-decisions transfer table
(docs/results/equal_decisions/transfer/transfer_table.csv, assembled in its sitting from the
per-method summary.csv and trials.csv next to it) from those same files."""
import csv
import shutil
from pathlib import Path

from parl.report.transfer_table import main

ROOT = Path(__file__).resolve().parents[1]
ED = ROOT / "docs/results/equal_decisions/transfer"
METHODS = ("apf", "tcp_vel", "tcp_pose", "vices")


def sweep_like(tmp_path: Path) -> Path:
    for m in METHODS:
        d = tmp_path / "sweep" / f"transfer_{m}"
        d.mkdir(parents=True)
        shutil.copy(ED / f"{m}_summary.csv", d / "summary.csv")
        shutil.copy(ED / f"{m}_trials.csv", d / "trials.csv")
    return tmp_path / "sweep"


def test_rebuilds_the_committed_equal_decisions_table(tmp_path, capsys):
    sw = sweep_like(tmp_path)
    args = [f"{m}={sw / f'transfer_{m}'}" for m in METHODS]     # the committed table's method order
    assert main([*args, "--out", str(tmp_path / "out")]) == 0
    with open(tmp_path / "out/transfer_table.csv") as f, open(ED / "transfer_table.csv") as g:
        assert list(csv.reader(f)) == list(csv.reader(g))
    md = (tmp_path / "out/transfer_table.md").read_text()
    assert "| nominal | 8/9, 4.6 mm, 17.1 N | 0/9, 54.0 mm, 24.5 N | 0/9, 18.7 mm, 99.3 N, 3 stops |" in md
    assert md == capsys.readouterr().out.rstrip("\n") + "\n"


def test_sweep_dir_source_and_bad_input(tmp_path, capsys):
    sw = sweep_like(tmp_path)
    assert main([str(sw), "--out", str(tmp_path / "o")]) == 0   # transfer_* subdirs, sorted by name
    first = [r["method"] for r in csv.DictReader(open(tmp_path / "o/transfer_table.csv"))]
    assert list(dict.fromkeys(first)) == sorted(METHODS)
    assert main([str(tmp_path / "o"), "--out", str(tmp_path / "p")]) == 2
    assert "no transfer_<action>/ dir" in capsys.readouterr().err
    assert main([str(sw), f"apf={sw / 'transfer_apf'}", "--out", str(tmp_path / "p")]) == 2
    assert "given twice" in capsys.readouterr().err
    assert main([f"apf={tmp_path / 'missing'}", "--out", str(tmp_path / "p")]) == 2
    assert "summary.csv" in capsys.readouterr().err


def test_a_tasks_record_is_carried_into_the_table(tmp_path):
    """summary.csv columns beyond the common ones (surface following's band fractions) reach the
    csv and the markdown cells; a table without them is unchanged (the test above)."""
    d = tmp_path / "sf"
    d.mkdir()
    (d / "summary.csv").write_text(
        "condition,trials,success_rate,final_distance_mm,peak_force,completion_time,path_progress,band_path_fraction\n"
        "nominal,9,0.8889,8.967,13.47,6.042,0.9755,0.935\n"
        "franky_fr3,9,0.1111,19.42,15.87,7.03,0.4526,0.3663\n")
    (d / "trials.csv").write_text("condition,trial,sim_error\nnominal,0,\nfranky_fr3,0,\n")
    assert main([f"apf={d}", "--out", str(tmp_path / "out")]) == 0
    rows = list(csv.DictReader(open(tmp_path / "out/transfer_table.csv")))
    assert [r["band_path_fraction"] for r in rows] == ["0.935", "0.366"]
    md = (tmp_path / "out/transfer_table.md").read_text()
    assert "| franky_fr3 | 1/9, 19.4 mm, 15.9 N, path progress 0.45, band path fraction 0.37 |" in md
    assert "the means of the task's record (path_progress, band_path_fraction)" in md
