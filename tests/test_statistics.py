"""parl.report.statistics: IQM / mean / CIs, probability of improvement, curves on a shared grid,
first 100 %, motion quality vs the best baseline on hand-written runs whose answers are known, and
the CLI on the committed docs/results/common_budget runs (older CSVs: no gradient_step, no filtered
force, no 100 Hz acceleration)."""
from __future__ import annotations

import csv
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd   # project dependencies (pyproject): a missing one fails here, it is not skipped
import pytest
from rliable import metrics as rlm

from parl.report import statistics as S
from parl.report.__main__ import main as report_main
from parl.report.load import load

REPO = Path(__file__).resolve().parents[1]
COMMON = REPO / "docs" / "results" / "common_budget" / "runs"
REPS = 200
TRAIN_HEADER = ["physics_step", "decision_step", "gradient_step", "episode", "return", "success", "final_distance",
                "endpoint_err_x", "endpoint_err_y", "sim_error", "wall_time"]
EVAL_BASE = ["physics_step", "decision_step", "gradient_step", "grid_x_mm", "grid_y_mm", "trial", "success",
             "final_distance", "peak_force", "peak_force_true", "torque_variation", "rms_acceleration", "path_length",
             "completion_time", "return"]
NEW = ["peak_force_filtered", "rms_acceleration_100hz"]
N_EP = 4   # episodes per checkpoint: success rates in quarters


def _write(path, header, rows):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)


def make_run(root: Path, action: str, seed: int, ckpts, new_columns=True, train=None):
    """A run dir whose checkpoint k is ckpts[k] = dict(step, successes (of N_EP), tv=..., pf=...,
    dist=..., grad=...); decisions = step // 10. train: [(physics_step, wall_time)]."""
    d = root / f"{action}_s{seed}"
    d.mkdir(parents=True)
    (d / "config.yaml").write_text(f"seed: {seed}\nbudget_physics_steps: 1000\naction:\n  name: {action}\n"
                                   "eval:\n  grid_mm: [0.0, 1.0]\n  trials: 1\n")
    train = train or [(c["step"] + 5, 10.0 + c["step"] / 10) for c in ckpts]
    _write(d / "train.csv", TRAIN_HEADER,
           [[s, s // 10, 0, i, 1.0, 0, 0.01, 0.0, 0.0, 0, w] for i, (s, w) in enumerate(train)])
    header = EVAL_BASE + (NEW if new_columns else [])
    rows = []
    for c in ckpts:
        for e in range(N_EP):
            ok = int(e < c["successes"])
            r = [c["step"], c["step"] // 10, c.get("grad", c["step"] // 2), 0.0, 0.0, e, ok, c.get("dist", 0.01),
                 c.get("pf", 5.0), 4.0, c.get("tv", 0.002), c.get("acc", 0.05), c.get("pl", 0.1), "nan", 1.0]
            if new_columns:
                r += [c.get("pf", 5.0) / 2, c.get("acc", 0.05) / 2]
            rows.append(r)
    _write(d / "eval.csv", header, rows)
    return d


def no_eval_run(root: Path, action: str, seed: int):
    d = root / f"{action}_s{seed}"
    d.mkdir(parents=True)
    (d / "config.yaml").write_text(f"seed: {seed}\naction:\n  name: {action}\n")
    _write(d / "train.csv", TRAIN_HEADER, [[100, 10, 0, 1, 1.0, 0, 0.01, 0.0, 0.0, 0, 3.0]])
    return d


def stats(root, **kw):
    return S.compute(load([root]), reps=kw.pop("reps", REPS), **kw)


def row(df, **sel):
    m = np.ones(len(df), bool)
    for k, v in sel.items():
        m &= (df[k] == v).to_numpy()
    assert m.sum() == 1, (sel, m.sum())
    return df[m].iloc[0]


# ------------------------------------------------------------------------------------------------


def test_iqm_matches_rliable_on_known_values():
    v = np.array([0.0, 0.0, 1.0, 2.0, 3.0, 4.0, 100.0, 100.0])
    iqm, mean = S.iqm_and_mean(v[:, None])
    assert iqm == pytest.approx(2.5)            # sorted, 2 cut at each end: mean(1, 2, 3, 4)
    assert mean == pytest.approx(26.25)
    assert iqm == pytest.approx(rlm.aggregate_iqm(v[:, None]))
    three = np.array([[0.0], [0.5], [1.0]])
    assert S.iqm_and_mean(three)[0] == pytest.approx(0.5)   # 3 runs: int(0.75) = 0 cut, IQM = mean
    curves = np.random.default_rng(0).random((5, 1, 7))
    assert np.allclose(S.iqm_and_mean(curves)[:7], [rlm.aggregate_iqm(curves[:, :, j]) for j in range(7)])


def test_aggregate_ci_probability_of_improvement_and_degenerate_methods(tmp_path):
    # PA-RL: 4 seeds with best success 0, 1/4, 2/4, 4/4; tcp_vel: 3 seeds always 0; tcp_pose: the
    # same per-seed scores as PA-RL (seeds 0..3); vices: one seed; a 5th method with no eval rows.
    for s, k in enumerate((0, 1, 2, 4)):
        make_run(tmp_path, "apf", s, [dict(step=0, successes=0), dict(step=100, successes=k)])
        make_run(tmp_path, "tcp_pose", s, [dict(step=0, successes=0), dict(step=100, successes=k)])
    for s in range(3):
        make_run(tmp_path, "tcp_vel", s, [dict(step=0, successes=0), dict(step=100, successes=0)])
    make_run(tmp_path, "vices", 0, [dict(step=0, successes=1), dict(step=100, successes=3)])
    no_eval_run(tmp_path, "other", 0)
    st = stats(tmp_path)
    a = st.aggregate
    iqm = row(a, method="apf", checkpoint="best", statistic="IQM")
    mean = row(a, method="apf", checkpoint="best", statistic="mean")
    assert iqm.success_pct == pytest.approx(37.5)       # 4 seeds: cut 1 each end, mean(25, 50)
    assert mean.success_pct == pytest.approx(43.75)
    for r in (iqm, mean):
        assert 0.0 <= r.ci_low_pct <= r.success_pct <= r.ci_high_pct <= 100.0
        assert r.ci_high_pct > r.ci_low_pct and r.n_seeds == 4
    zero = row(a, method="tcp_vel", checkpoint="last", statistic="IQM")
    assert (zero.success_pct, zero.ci_low_pct, zero.ci_high_pct) == (0.0, 0.0, 0.0)
    one = row(a, method="vices", checkpoint="best", statistic="mean")
    assert one.success_pct == one.ci_low_pct == one.ci_high_pct == 75.0 and "1 seed" in one.note
    none = row(a, method="other", checkpoint="best", statistic="IQM")
    assert none.n_seeds == 0 and math.isnan(none.success_pct) and none.note == "no evaluated seed"

    imp = st.improvement
    assert set(imp["baseline"]) == {"tcp_vel", "tcp_pose", "vices", "other"}
    p = row(imp, baseline="tcp_pose", checkpoint="best")
    assert p.probability == pytest.approx(0.5)          # identical scores
    p = row(imp, baseline="tcp_vel", checkpoint="best")
    # apf (0, .25, .5, 1) vs tcp_vel (0, 0, 0): 9 of 12 pairs greater, 3 ties -> (9 + 1.5) / 12
    assert p.probability == pytest.approx(10.5 / 12)
    assert p.ci_low <= p.probability <= p.ci_high
    assert math.isnan(row(imp, baseline="other", checkpoint="best").probability)

    # determinism: same seed, same CIs, the caller's global numpy RNG state untouched
    np.random.seed(123)
    before = np.random.get_state()[1].copy()
    groups = load([tmp_path])
    again = S.aggregate_table(groups, S.checkpoint_table(groups), S.Bootstrap(reps=REPS, seed=0))
    assert (np.random.get_state()[1] == before).all()
    pd.testing.assert_frame_equal(again, st.aggregate)
    v = np.random.default_rng(0).random((6, 1))
    ci = [S.Bootstrap(reps=REPS, seed=k).estimates(v, S.iqm_and_mean)[1] for k in (0, 0, 1)]
    assert np.array_equal(ci[0], ci[1]) and not np.array_equal(ci[0], ci[2])   # the seed is used
    assert st.bootstrap.seed == 0 and st.bootstrap.reps == REPS

    md = S.markdown(st)
    assert "n/a" in md and "no evaluated seed" in md and "1 seed" in md


def test_probability_of_improvement_dominating_method(tmp_path):
    for s in range(3):
        make_run(tmp_path, "apf", s, [dict(step=0, successes=3 + (s == 0))])
        make_run(tmp_path, "tcp_vel", s, [dict(step=0, successes=s)])
    p = row(stats(tmp_path).improvement, baseline="tcp_vel", checkpoint="last")
    assert p.probability == 1.0 and p.ci_low == 1.0 and p.ci_high == 1.0


def test_curves_on_a_shared_grid_wall_clock_and_first_100(tmp_path):
    # seed 0 evaluates at 0, 100, 200 (0, 2/4, 4/4); seed 1 at 0, 200, 300 (0, 4/4, 4/4):
    # the shared physics-step grid is [0, 200]; at 100 seed 0 has 0.5, seed 1 (linear) 0.5.
    make_run(tmp_path, "apf", 0, [dict(step=0, successes=0, grad=0), dict(step=100, successes=2, grad=0),
                                  dict(step=200, successes=4, grad=50)],
             train=[(50, 11.0), (100, 12.0), (150, 13.0)])
    make_run(tmp_path, "apf", 1, [dict(step=0, successes=0), dict(step=200, successes=4), dict(step=300, successes=4)])
    st = stats(tmp_path, n_points=5)
    c = st.curves["physics_step"]
    assert np.allclose(c["x_value"], [0, 50, 100, 150, 200])
    assert np.allclose(c["mean_pct"], [0, 25, 50, 75, 100])
    assert (c["mean_low_pct"] <= c["mean_pct"] + 1e-9).all() and (c["mean_pct"] <= c["mean_high_pct"] + 1e-9).all()
    assert np.allclose(c.loc[c.x_value == 100, ["mean_low_pct", "mean_high_pct"]], 50)   # both seeds 0.5
    d = st.curves["decision_step"]
    assert np.allclose(d["x_value"], [0, 5, 10, 15, 20]) and np.allclose(d["mean_pct"], [0, 25, 50, 75, 100])
    # gradient step 0 at two checkpoints of seed 0: the later (2/4) one is kept
    assert np.allclose(S.interpolate_onto([0, 0, 50], [0.0, 0.5, 1.0], np.array([0.0, 25.0])), [0.5, 0.75])
    # wall clock: train.csv's wall_time at the last row at or before the checkpoint; 0 before any row
    w = st.checkpoints[st.checkpoints.seed == 0].set_index("physics_step")["wall_time"]
    assert w.to_dict() == {0: 0.0, 100: 12.0, 200: 13.0}

    f = st.first_100.set_index("seed")
    assert f.loc[0, "reached"] and f.loc[0, "physics_step"] == 200 and f.loc[0, "decision_step"] == 20
    assert f.loc[0, "gradient_step"] == 50 and f.loc[0, "wall_time"] == 13.0
    assert f.loc[1, "physics_step"] == 200 and f.loc[1, "decision_step"] == 20
    # best checkpoint: the earlier of equal scores (parl.evaluation.selection); last: the latest
    b = st.checkpoints[st.checkpoints.seed == 1]
    assert b.loc[b.is_best, "physics_step"].tolist() == [200] and b.loc[b.is_last, "physics_step"].tolist() == [300]


def test_curves_far_apart_get_a_log_axis(tmp_path):
    # equal simulated time: one method makes 100x the decisions of the other in the same physics steps
    make_run(tmp_path, "apf", 0, [dict(step=0, successes=0), dict(step=1000, successes=4)])
    make_run(tmp_path, "tcp_vel", 0, [dict(step=0, successes=0), dict(step=100_000, successes=2)])
    st = stats(tmp_path, n_points=5)
    assert S.wide_span(st.curves["decision_step"])
    assert not S.wide_span(st.curves["decision_step"][lambda d: d["method"] == "apf"])
    fig = S.fig_curves(st)
    scales = {ax.get_xlabel().split(",")[0]: ax.get_xscale() for ax in fig.axes}
    assert scales["policy decisions"] == "log"
    assert all(min(line.get_xdata()) > 0 for line in fig.axes[0].get_lines())   # 0 has no place on it


def test_first_100_never_and_change_vs_best_baseline(tmp_path):
    # baselines: tcp_vel IQM best success 25 %, vices 75 % -> best baseline vices (not the paper's first)
    for s in range(2):
        make_run(tmp_path, "apf", s, [dict(step=0, successes=4, tv=0.001, pf=6.0)])
        make_run(tmp_path, "tcp_vel", s, [dict(step=0, successes=1, tv=0.010, pf=1.0)])
        make_run(tmp_path, "vices", s, [dict(step=0, successes=3, tv=0.004 if s else 0.002, pf=8.0)],
                 new_columns=False)
    st = stats(tmp_path)
    assert st.best_baseline == "vices"
    mq = st.motion_quality
    tv = row(mq, method="apf", checkpoint="best", metric="torque_variation")
    assert tv["mean"] == pytest.approx(0.001) and tv["std"] == 0.0
    assert tv.change_vs_best_baseline_pct == pytest.approx(100 * (0.001 - 0.003) / 0.003)   # -66.7 %: lower
    assert row(mq, method="apf", checkpoint="best", metric="peak_force").change_vs_best_baseline_pct \
        == pytest.approx(-25.0)
    assert row(mq, method="tcp_vel", checkpoint="last", metric="torque_variation").change_vs_best_baseline_pct \
        == pytest.approx(100 * (0.010 - 0.003) / 0.003)
    vt = row(mq, method="vices", checkpoint="best", metric="torque_variation")
    assert vt.change_vs_best_baseline_pct == 0.0 and vt.ci_low <= 0.003 <= vt.ci_high
    assert vt["std"] == pytest.approx(np.std([0.002, 0.004], ddof=1))
    # the filtered force: present for apf (half the raw), absent for vices -> n/a, no change
    assert row(mq, method="apf", checkpoint="best", metric="peak_force_filtered")["mean"] == pytest.approx(3.0)
    vf = row(mq, method="vices", checkpoint="best", metric="peak_force_filtered")
    assert math.isnan(vf["mean"]) and "no peak_force_filtered" in vf.note
    assert math.isnan(row(mq, method="apf", checkpoint="best", metric="peak_force_filtered")
                      .change_vs_best_baseline_pct)
    f = st.first_100
    assert f[f.method == "apf"]["reached"].all() and not f[f.method != "apf"]["reached"].any()
    assert f[f.method == "vices"]["physics_step"].isna().all()
    md = S.markdown(st)
    assert "**VICES**" in md and "-66.7 %" in md and "never" in md


def test_cli_on_committed_common_budget_runs(tmp_path):
    out = tmp_path / "report"
    assert report_main([str(COMMON), "--out", str(out), "--bootstrap-reps", "50", "--bootstrap-seed", "3",
                        "--curve-points", "20"]) == 0
    names = {"statistics.md", "aggregate.csv", "improvement.csv", "first_100.csv", "motion_quality.csv",
             "checkpoints.csv", "success_curves.png", "results.md", "task_performance.png"}
    names |= {f"curves_{x}.csv" for x, _ in S.CURVE_AXES}
    assert names <= {p.name for p in out.iterdir()}
    agg = pd.read_csv(out / "aggregate.csv")
    assert len(agg) == 4 * 2 * 2 and set(agg.n_seeds) == {3}
    # TCP-Vel's seeds' best checkpoints: 0/27, 1/27, 3/27 -> mean 4/81
    assert row(agg, method="tcp_vel", checkpoint="best", statistic="mean").success_pct == pytest.approx(400 / 81)
    assert row(agg, method="apf", checkpoint="best", statistic="IQM").success_pct == 0.0
    imp = pd.read_csv(out / "improvement.csv")
    assert row(imp, baseline="tcp_pose", checkpoint="best").probability == 0.5   # both all zero
    mq = pd.read_csv(out / "motion_quality.csv")
    old = mq[mq.metric.isin(["peak_force_filtered", "rms_acceleration_100hz"])]
    assert len(old) == 4 * 2 * 2 and old["mean"].isna().all()       # older CSVs: n/a
    assert mq[mq.metric == "torque_variation"]["mean"].notna().all()
    assert (mq.best_baseline == "tcp_vel").all()
    assert pd.read_csv(out / "curves_gradient_step.csv").empty          # no gradient_step column
    assert len(pd.read_csv(out / "curves_decision_step.csv")) == 4 * 20
    assert (pd.read_csv(out / "first_100.csv")["reached"] == False).all()  # noqa: E712
    md = (out / "statistics.md").read_text()
    assert "n/a" in md and "50 replications" in md and "seeded 3" in md and "never" in md
    assert "[statistics.md](statistics.md)" in (out / "results.md").read_text()


def test_report_core_does_not_import_pandas_or_rliable():
    code = ("import sys, parl.report, parl.report.load, parl.report.summary, parl.report.figures, "
            "parl.report.tables, parl.report.__main__, parl.evaluation.selection; "
            "bad = [m for m in ('pandas', 'rliable') if m in sys.modules]; assert not bad, bad")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, timeout=60)
    assert p.returncode == 0, p.stderr


def test_wall_clock_column_of_eval_csv_wins(tmp_path):
    d = make_run(tmp_path, "apf", 0, [dict(step=0, successes=0), dict(step=100, successes=4)])
    ev = pd.read_csv(d / "eval.csv")
    ev["wall_time"] = np.where(ev.physics_step == 0, 1.5, 42.0)
    ev.to_csv(d / "eval.csv", index=False)
    st = stats(tmp_path)
    c = st.checkpoints
    assert c["wall_time"].tolist() == [1.5, 42.0] and set(c.wall_time_source) == {"eval.csv wall_time"}
    assert row(st.first_100, seed=0).wall_time == 42.0


def test_one_best_baseline_rule():
    """pick_best_baseline is the rule both report paths use: highest success, ties to the lower
    final distance, then the order given; PA-RL and unevaluated methods never win."""
    import math

    from parl.report.summary import pick_best_baseline, seed_iqm

    assert pick_best_baseline([("apf", 90.0, 1.0), ("tcp_vel", 0.0, 30.0), ("tcp_pose", 3.7, 40.0)]) == "tcp_pose"
    assert pick_best_baseline([("tcp_vel", 0.0, 30.0), ("tcp_pose", 0.0, 20.0), ("vices", 0.0, 20.0)]) == "tcp_pose"
    assert pick_best_baseline([("tcp_vel", math.nan, 1.0), ("vices", 0.0, math.nan)]) == "vices"
    assert pick_best_baseline([("apf", 50.0, 1.0), ("tcp_vel", math.nan, 1.0)]) is None
    # IQM over seeds: 25 % cut at each end (rliable's aggregate_iqm for one task)
    assert seed_iqm([0, 10, 10, 100]) == 10.0
    assert seed_iqm([0, 30, 60]) == 30.0


# -- the statistics a claim carries (parl.report.statistics: SeedEpisodes, evidence) ----------------
def test_relabelings_enumerate_splits_and_sign_flips_observed_first():
    from parl.report.statistics import relabelings
    c = relabelings(3, 3)
    assert c.shape == (20, 6) and np.allclose(c.sum(1), 0)
    assert np.allclose(c[0], [1 / 3] * 3 + [-1 / 3] * 3)
    assert len({tuple(r) for r in c}) == 20
    f = relabelings(3)
    assert f.shape == (8, 3) and np.allclose(f[0], 1 / 3) and len({tuple(r) for r in f}) == 8


def test_permutation_p_and_its_floor_at_the_seeds_run():
    from parl.report.statistics import Bootstrap, SeedEpisodes, evidence
    bs = Bootstrap(reps=400)
    a = SeedEpisodes.of("a", [[1.0, 1.1], [1.2, 1.3], [1.1, 1.2]])
    b = SeedEpisodes.of("b", [[0.1, 0.2], [0.0, 0.1], [0.2, 0.3]])
    e = evidence(a, b, bs)
    # every seed of A above every seed of B: the observed split and its mirror of 20
    assert e.p == pytest.approx(0.1) and e.smallest_p == pytest.approx(0.1) and e.seeds == (3, 3)
    assert e.difference == pytest.approx(1.0) and e.low > 0 and math.isinf(e.detectable)
    assert e.label == "suggestive"          # the interval excludes 0, p cannot reach 0.05 at 3 + 3
    one = evidence(a, 0.0, bs)               # against a value: 2 of 8 sign flips reach it
    assert one.p == pytest.approx(0.25) and one.seeds == (3,)


def test_the_two_level_interval_counts_episode_noise():
    """45 of 45 successes on each of 3 seeds is not certain: with half an episode of prior on each
    outcome, the interval's low end falls below 100 % (seeds only: [100, 100])."""
    from parl.report.statistics import Bootstrap, SeedEpisodes, interval
    bs = Bootstrap(reps=2000)
    m, lo, hi = interval(SeedEpisodes.of("all", [np.ones(45)] * 3, support=(0, 1)), bs)
    assert m == 1.0 and 0.95 < lo < 0.995 and hi == 1.0
    # noisy episodes widen a seed-identical condition's interval
    rng = np.random.default_rng(0)
    noisy = SeedEpisodes.of("noisy", [rng.random(45) < 0.5 for _ in range(3)], support=(0, 1))
    _, lo2, hi2 = interval(noisy, bs)
    assert hi2 - lo2 > 0.15


def test_the_detectable_difference_shrinks_with_more_seeds():
    from parl.report.statistics import Bootstrap, SeedEpisodes, evidence
    bs = Bootstrap(reps=400)
    rng = np.random.default_rng(1)
    small = [SeedEpisodes.of(k, [rng.normal(0, 1, 20) + rng.normal(0, 0.5) for _ in range(5)]) for k in "ab"]
    large = [SeedEpisodes.of(k + "L", [rng.normal(0, 1, 20) + rng.normal(0, 0.5) for _ in range(10)]) for k in "ab"]
    d5, d10 = evidence(*small, bs).detectable, evidence(*large, bs).detectable
    assert math.isfinite(d5) and math.isfinite(d10) and d10 < d5


def test_evidence_labels():
    from parl.report.statistics import evidence_label
    assert evidence_label(0.1, 0.3, 0.01) == "established"
    assert evidence_label(-0.1, 0.3, 0.01) == "suggestive" == evidence_label(0.1, 0.3, 0.2)
    assert evidence_label(-0.1, 0.3, 0.2) == "open"
