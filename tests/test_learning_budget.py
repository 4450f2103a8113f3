"""parl.report.learning_budget: the plateau rule on constructed curves (each verdict), the seeds'
alignment by evaluation, and the budget sentence naming what is missing."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from parl.report import learning_budget as LB

STEPS = np.arange(21) * 250_000.0
CONFIG = Path(__file__).resolve().parents[1] / "docs" / "results" / "confirmatory" / "runs" / "apf_s0" / "config.yaml"


def curve(success, seeds=1, condition="apf") -> LB.Curve:
    s = np.asarray(success, dtype=float)
    return LB.Curve(condition, tuple(range(seeds)), STEPS[:len(s)], np.tile(s, (seeds, 1)))


def test_smoothed_is_a_trailing_mean_over_the_window():
    np.testing.assert_allclose(LB.smoothed(np.array([0, 4, 8, 0, 4, 8]), window=3), [0, 2, 4, 4, 4, 4])


def test_a_step_to_a_level_is_flat_from_where_the_running_mean_enters_the_band():
    s = np.r_[np.zeros(8), np.full(13, 0.8)]
    p = LB.plateau(curve(s))
    assert p.level == pytest.approx(0.8) and p.slope == pytest.approx(0.0, abs=1e-12)
    # the 4-evaluation mean first reads > 0.7 once all four evaluations are at the level: index 11
    assert p.onset == STEPS[11] and p.verdict == "flat from 2.75x10^6"


def test_a_ramp_up_to_the_cap_is_still_rising():
    p = LB.plateau(curve(np.linspace(0, 0.9, 21)))
    assert p.slope == pytest.approx(0.9 / 5, rel=1e-9) and p.verdict == "still rising"


def test_a_dip_in_the_last_million_steps_is_not_flat_by_the_cap():
    # level 0.8 with one evaluation at 0.3 in the middle of the slope's span (no slope) whose
    # running mean leaves the band until the last evaluation
    s = np.r_[np.zeros(8), np.full(13, 0.8)]
    s[16] = 0.3
    p = LB.plateau(curve(s))
    assert abs(p.slope) <= LB.BAND and p.onset == STEPS[20] and p.verdict == "not flat by the cap"


def test_nothing_learned_is_no_success():
    assert LB.plateau(curve(np.zeros(21))).verdict == "no success"


def test_one_seed_leaving_the_band_moves_the_onset_later():
    s = np.r_[np.zeros(8), np.full(13, 0.8)]
    noisy = s.copy()
    noisy[14:18] = 0.3                                  # a dip of 4 evaluations
    a, b = LB.plateau(curve(s)), LB.plateau(LB.Curve("apf", (0, 1), STEPS, np.stack([s, noisy])))
    assert b.onset > a.onset


def _run(root, name, seed, success, steps):
    """A finished PA-RL run (the committed seed 0's config, another seed) with 3 episodes per evaluation."""
    d = root / name
    d.mkdir(parents=True)
    config = yaml.safe_load(CONFIG.read_text())
    config["seed"] = seed
    (d / "config.yaml").write_text(yaml.safe_dump(config))
    (d / "summary.json").write_text(json.dumps({"finished": True}))
    (d / "train.csv").write_text("physics_step\n")
    rows = [{"physics_step": int(st), "trial": t, "success": int(t < round(3 * v))}
            for st, v in zip(steps, success) for t in range(3)]
    pd.DataFrame(rows).to_csv(d / "eval.csv", index=False)


def test_curves_average_seeds_evaluation_by_evaluation_and_skip_unfinished_runs(tmp_path):
    _run(tmp_path, "apf_s0", 0, [0, 1 / 3, 1], [0, 250_100, 500_300])
    _run(tmp_path, "apf_s1", 1, [0, 1, 1], [0, 250_900, 500_100])
    _run(tmp_path, "apf_s2", 2, [1, 1, 1], [0, 250_000, 500_000])
    (tmp_path / "apf_s2" / "summary.json").write_text(json.dumps({"finished": False}))
    cs = LB.curves([tmp_path])
    assert list(cs) == ["apf"] and cs["apf"].seeds == (0, 1)
    np.testing.assert_allclose(cs["apf"].success, [0, 2 / 3, 1])
    np.testing.assert_allclose(cs["apf"].steps, [0, 250_500, 500_200])


def test_the_budget_sentence_names_the_rising_and_the_missing():
    cs = {"apf": curve(np.r_[np.zeros(8), np.full(13, 0.8)]),
          "tcp_pose": curve(np.linspace(0, 0.9, 21), condition="tcp_pose")}
    text = LB.budget_sentence(cs)
    assert text.startswith("Budget 5x10^6 physics steps per run")
    assert "Flat by the rule: PA-RL (the latest from 2.75x10^6)" in text
    assert "Not flat: TCP-Pose (still rising); at this budget its figure is read before a plateau" in text
    assert "No finished curve yet for VICES" in text
    cs["vices"] = curve(np.r_[np.zeros(4), np.full(17, 0.9)], condition="vices")
    assert "No finished curve yet" not in LB.budget_sentence(cs)
