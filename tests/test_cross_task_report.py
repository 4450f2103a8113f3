"""parl.report.cross_task: the verdict rule (each branch, on constructed differences) and the page
built by its command from committed held-out runs (a task read against a copy of itself)."""
from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from parl.report.cross_task import QUESTIONS, verdict
from parl.report.statistics import Evidence

ROOT = Path(__file__).resolve().parents[1]
RUNS = ROOT / "docs" / "results" / "confirmatory" / "runs"


def ev(difference, low, high, p):
    return Evidence(difference, low, high, p, 0.001, 0.1, (10, 10))


@pytest.mark.parametrize("reference, other, want", [
    (ev(-0.2, -0.3, -0.1, 0.01), ev(-0.1, -0.2, -0.05, 0.01), "holds"),
    (ev(-0.2, -0.3, -0.1, 0.01), ev(+0.1, +0.05, +0.2, 0.01), "**reverses**"),
    (ev(-0.2, -0.3, +0.1, 0.01), ev(+0.1, +0.05, +0.2, 0.01), "**reverses**"),   # suggestive there: still a conclusion
    (ev(-0.2, -0.3, -0.1, 0.01), ev(+0.1, -0.05, +0.2, 0.03), "open (suggestive, opposite direction)"),
    (ev(-0.2, -0.3, -0.1, 0.01), ev(-0.1, -0.3, +0.2, 0.4), "open (open, same direction)"),
    (ev(-0.2, -0.3, +0.1, 0.2), ev(-0.1, -0.2, -0.05, 0.01), "no conclusion on the reference task"),
    (ev(-0.2, -0.3, -0.1, 0.01), None, "not run"),
    (None, ev(-0.1, -0.2, -0.05, 0.01), "not run on the reference task"),
])
def test_verdict(reference, other, want):
    assert verdict(reference, other) == want


def _copy_runs(dst: Path, names) -> Path:
    for r in names:
        (dst / r).mkdir(parents=True)
        for f in ("config.yaml", "train.csv", "eval.csv", "heldout.csv", "heldout.json", "summary.json"):
            shutil.copy(RUNS / r / f, dst / r / f)
    return dst


def test_the_page_reads_a_task_against_itself(tmp_path):
    """The committed PA-RL and VICES seeds 0-2 as the reference and again under another name: the
    copy's every difference is the reference's, and its verdict the rule's for that difference."""
    runs = _copy_runs(tmp_path / "runs", [f"{c}_s{s}" for c in ("apf", "vices") for s in range(3)])
    out = tmp_path / "page"
    p = subprocess.run([sys.executable, "-m", "parl.report.cross_task", str(runs), f"copy={runs}", "--out", str(out),
                        "--reps", "300", "--cpu", "test CPU"], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    page = (out / "README.md").read_text()
    assert "## peg_in_hole\n" in page and "## copy\n" in page and "Runs trained on: test CPU." in page
    # each task's method table and learning-curve table
    assert page.count("| PA-RL | 3 |") == 4 and (out / "cross_task.png").stat().st_size > 0
    curves = pd.read_csv(out / "learning_curves.csv")
    assert set(curves["task"]) == {"peg_in_hole", "copy"} and set(curves["condition"]) == {"apf", "vices"}
    by = {t: g.drop(columns="task").reset_index(drop=True) for t, g in curves.groupby("task")}
    pd.testing.assert_frame_equal(by["peg_in_hole"], by["copy"])
    assert (out / "learning_curves.png").stat().st_size > 0
    q = pd.read_csv(out / "questions.csv")
    assert len(q) == 2 * len(QUESTIONS) and list(q["task"].unique()) == ["peg_in_hole", "copy"]
    ref, copy = q[q["task"] == "peg_in_hole"].reset_index(), q[q["task"] == "copy"].reset_index()
    pd.testing.assert_series_equal(ref["difference"], copy["difference"])
    ran = copy["difference"].notna()
    assert ran.sum() == 5                     # the PA-RL - VICES questions; no other condition here
    for (_, r), (_, c) in zip(ref[ran].iterrows(), copy[ran].iterrows()):
        e = Evidence(r["difference"], r["low"], r["high"], r["p"], r["smallest_p"], r["detectable"], (3, 3))
        assert c["verdict"] == verdict(e, e)
    assert set(copy.loc[~ran, "verdict"]) == {"not run on the reference task"}


def test_two_paths_of_one_name_are_refused(tmp_path):
    runs = _copy_runs(tmp_path / "runs", ["apf_s0"])
    p = subprocess.run([sys.executable, "-m", "parl.report.cross_task", str(runs), str(runs), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert p.returncode == 2 and "same task name (peg_in_hole, peg_in_hole)" in p.stderr and "NAME=PATH" in p.stderr
    assert "Traceback" not in p.stderr


@pytest.mark.long
def test_the_committed_task_pages_rebuild_from_their_committed_runs(tmp_path):
    """docs/results/tasks is what scripts/tasks_pages.sh makes of the committed runs: each task's
    held-out page and the cross-task page, byte for byte."""
    import os

    p = subprocess.run(["bash", "scripts/tasks_pages.sh"], cwd=ROOT, capture_output=True, text=True, timeout=900,
                       env={**os.environ, "OUT": str(tmp_path), "PY": sys.executable})
    assert p.returncode == 0, p.stderr[-2000:]
    committed = ROOT / "docs" / "results" / "tasks"
    for name in ("README.md", "questions.csv", "learning_curves.csv", "surface_following/README.md", "surface_following/claims.csv",
                 "peg_in_hole_tight/README.md", "peg_in_hole_tight/runs.csv"):
        assert (tmp_path / name).read_bytes() == (committed / name).read_bytes(), name
