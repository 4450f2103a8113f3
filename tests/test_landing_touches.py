"""docs/results/confirmatory/landing_touches.py: the slide-direction classes, the per-run summary, the refusal of
a run without a held-out evaluation or of a pick without weights, and the replay of a committed
export reproducing the committed per-episode rows."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "docs" / "results" / "confirmatory" / "landing_touches.py"   # beside the study's page
spec = importlib.util.spec_from_file_location("landing_touches", SCRIPT)
L = importlib.util.module_from_spec(spec)
spec.loader.exec_module(L)


@pytest.mark.parametrize("deg, cls", [(0.0, "away from the robot"), (44.0, "away from the robot"), (330.0, "away from the robot"),
                                      (90.0, "sideways"), (300.0, "sideways"), (135.0, "toward the robot"),
                                      (180.0, "toward the robot"), (225.0, "toward the robot")])
def test_slide_direction_classes(deg, cls):
    assert L.direction_class(deg) == cls


def test_summary_groups_by_where_and_direction_and_takes_medians():
    df = pd.DataFrame([
        {"run": "a", "where": "top face", "slide_deg": 180.0, "per_vn_mu_vt": 400.0, "peak_N": 8.0, "axis_distance_mm": 10.0, "v_n_mm_s": 20.0, "v_t_mm_s": 20.0},
        {"run": "a", "where": "top face", "slide_deg": 170.0, "per_vn_mu_vt": 420.0, "peak_N": 8.0, "axis_distance_mm": 12.0, "v_n_mm_s": 20.0, "v_t_mm_s": 20.0},
        {"run": "a", "where": "top face", "slide_deg": 10.0, "per_vn_mu_vt": 650.0, "peak_N": 13.0, "axis_distance_mm": 14.0, "v_n_mm_s": 20.0, "v_t_mm_s": 20.0},
        {"run": "a", "where": "in hole", "slide_deg": 180.0, "per_vn_mu_vt": 90.0, "peak_N": 2.0, "axis_distance_mm": 1.9, "v_n_mm_s": 25.0, "v_t_mm_s": 5.0},
    ])
    s = L.summary(df).set_index(["where", "slide"])
    assert s.loc[("top face", "toward the robot"), "episodes"] == 2
    assert s.loc[("top face", "toward the robot"), "per_vn_mu_vt"] == pytest.approx(410.0)
    assert s.loc[("top face", "away from the robot"), "per_vn_mu_vt"] == pytest.approx(650.0)
    assert s.loc[("in hole", "-"), "episodes"] == 1      # inside the hole the direction is not classed


def test_a_run_without_heldout_is_refused_in_one_line(tmp_path, capsys):
    assert L.main([str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no heldout.json" in err[0]


def test_a_committed_export_reproduces_the_committed_landing_rows():
    """Two of PA-RL s0's held-out episodes (its shortest, out of order) replayed from the committed
    export_selected/ alone give the committed landing_touches.csv rows (from the checkpoint)."""
    results = ROOT / "docs" / "results" / "confirmatory"
    got = L.touches(results / "runs" / "apf_s0", "selected", from_exports=True, episodes=[23, 21])
    committed = pd.read_csv(results / "landing_touches.csv")
    want = committed[committed["run"] == "action=apf,experiment=confirmatory,seed=0"].set_index("episode_seed")
    assert list(got["episode_seed"]) == [7000023, 7000021]
    cols = [c for c in committed.columns if c not in ("run", "episode_seed")]
    for _, r in got.iterrows():
        w = want.loc[r["episode_seed"]]
        assert r["where"] == w["where"]
        for c in cols:
            if c != "where":
                assert r[c] == pytest.approx(w[c], rel=1e-12, abs=1e-12), c


def test_a_pick_without_an_export_is_refused_in_one_line(capsys):
    """apf_s1's earliest pick (step 3250958) is neither its selected nor its last: no export."""
    run = ROOT / "docs" / "results" / "confirmatory" / "runs" / "apf_s1"
    assert L.main([str(run), "--pick", "earliest", "--from-exports"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "earliest pick has no export: step 3250958 is not exported" in err[0]
