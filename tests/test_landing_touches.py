"""scripts/landing_touches.py: the slide-direction classes, the per-run summary and the refusal of
a run without a held-out evaluation (the replay itself needs a trained run's candidates/)."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("landing_touches", ROOT / "scripts" / "landing_touches.py")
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
