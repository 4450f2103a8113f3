"""parl.report: run discovery and grouping, best-checkpoint selection and summaries on hand-written
CSVs, CLI errors, and the full report (figures + results.md) on two real smoke runs (the session
fixture `real_sweep` of conftest.py; the notebooks are executed on it in test_notebooks.py)."""
from __future__ import annotations

import csv
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from parl.report import summary as S
from parl.report import tables as T
from parl.report.__main__ import main as report_main
from parl.report.load import ReportError, find_run_dirs, group_runs, load, load_run, read_csv

REPO = Path(__file__).resolve().parents[1]
TRAIN_HEADER = ["physics_step", "decision_step", "episode", "return", "success", "final_distance",
                "endpoint_err_x", "endpoint_err_y", "sim_error", "wall_time"]
EVAL_HEADER = ["physics_step", "decision_step", "grid_x_mm", "grid_y_mm", "trial", "success", "final_distance",
               "peak_force", "peak_force_true", "torque_variation", "rms_acceleration", "path_length",
               "completion_time", "return"]


# ------------------------------------------------------------------------------------------------
# hand-written fixtures


def write_csv(path: Path, header, rows) -> None:
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)


def train_row(step, ep, ret, success, err=(0.001, -0.002)):
    return [step, step // 16, ep, ret, success, math.hypot(*err), err[0], err[1], 0, 1.0]


def eval_row(step, success, dist, pf=5.0, tv=0.002, acc=0.05, pl=0.1, ct="nan", trial=0):
    return [step, step // 16, 0.0, 0.0, trial, success, dist, pf, pf / 2, tv, acc, pl, ct, 10.0]


def make_run(d: Path, action: str, seed: int, train_rows, eval_rows=None, budget=1000, grid=(0.0,), trials=1):
    d.mkdir(parents=True)
    (d / "config.yaml").write_text(
        f"seed: {seed}\nbudget_physics_steps: {budget}\naction:\n  name: {action}\n"
        f"env:\n  task:\n    success_lateral_tol: 0.0028\n"
        f"eval:\n  grid_mm: [{', '.join(map(str, grid))}]\n  trials: {trials}\n")
    write_csv(d / "train.csv", TRAIN_HEADER, train_rows)
    if eval_rows is not None:
        write_csv(d / "eval.csv", EVAL_HEADER, eval_rows)
    return d


def simple_run(d, action, seed, **kw):
    return make_run(d, action, seed, [train_row(100, 1, 1.0, 0), train_row(200, 2, 2.0, 1)],
                    [eval_row(0, 0, 0.05), eval_row(200, 1, 0.002, ct=1.5)], **kw)


# ------------------------------------------------------------------------------------------------
# load / grouping


def test_find_and_group_runs_in_paper_order(tmp_path):
    sweep = tmp_path / "multirun" / "2026-01-01_00-00-00"
    for action, seed in [("vices", 0), ("foo", 3), ("tcp_vel", 2), ("apf", 1), ("tcp_vel", 0), ("apf", 0),
                         ("bar", 0)]:
        simple_run(sweep / f"{action}_s{seed}", action, seed)
    (sweep / "apf_s0" / ".hydra").mkdir()
    (sweep / "apf_s0" / ".hydra" / "config.yaml").write_text("seed: 9\n")  # not a run dir: no train.csv
    (tmp_path / "broken").mkdir()
    (tmp_path / "broken" / "config.yaml").write_text("seed: 0\n")        # no train.csv: skipped
    dirs = find_run_dirs([tmp_path])
    assert len(dirs) == 7 and all((p / "train.csv").is_file() for p in dirs)
    groups = load([tmp_path])
    assert list(groups) == ["apf", "tcp_vel", "vices", "bar", "foo"]
    assert [r.seed for r in groups["apf"]] == [0, 1]
    assert [r.seed for r in groups["tcp_vel"]] == [0, 2]
    assert groups["apf"][0].label == "PA-RL" and groups["tcp_vel"][0].label == "TCP-Vel"
    assert groups["foo"][0].label == "foo" and groups["apf"][0].budget == 1000
    # a single run dir and a path to a file inside it are found too
    assert find_run_dirs([sweep / "vices_s0"]) == [(sweep / "vices_s0").resolve()]
    assert find_run_dirs([sweep / "vices_s0" / "train.csv"]) == [(sweep / "vices_s0").resolve()]


def test_duplicate_action_seed(tmp_path):
    make_run(tmp_path / "a", "apf", 0, [train_row(100, 1, 1.0, 0)], [eval_row(0, 0, 0.05)])
    make_run(tmp_path / "b", "apf", 0, [train_row(100, 1, 1.0, 0), train_row(900, 2, 1.0, 0)],
             [eval_row(0, 0, 0.05)])
    runs = [load_run(tmp_path / "a"), load_run(tmp_path / "b")]
    with pytest.raises(ReportError, match=r"two runs of apf seed 0.*[/\\]a and .*[/\\]b"):
        group_runs(runs)
    kept = group_runs(runs, duplicates="longest")["apf"]
    assert len(kept) == 1 and kept[0].path == tmp_path / "b"


def test_read_csv_parsing_and_torn_last_row(tmp_path, capsys):
    p = tmp_path / "x.csv"
    p.write_text("a,b,c\n1,True,nan\n2,False,\n3,1,2.5\n4,0")
    d = read_csv(p, ("a", "b"))
    np.testing.assert_array_equal(d["a"], [1, 2, 3])
    np.testing.assert_array_equal(d["b"], [1, 0, 1])
    assert np.isnan(d["c"][0]) and np.isnan(d["c"][1]) and d["c"][2] == 2.5
    assert "dropping incomplete last row" in capsys.readouterr().err
    with pytest.raises(ReportError, match=re.escape(str(p)) + r".*missing column\(s\) z"):
        read_csv(p, ("a", "z"))
    p.write_text("a,b\n1,x\n")
    with pytest.raises(ReportError, match="line 2, column b"):
        read_csv(p, ("a",))


def test_incomplete_last_checkpoint_is_dropped(tmp_path, capsys):
    rows = [eval_row(0, 0, 0.05, trial=t) for t in range(3)] + [eval_row(500, 1, 0.001, trial=0)]
    r = load_run(make_run(tmp_path / "r", "apf", 0, [train_row(100, 1, 1.0, 0)], rows, trials=3))
    assert list(r.eval_steps()) == [0]
    assert "has 1 of 3 episodes" in capsys.readouterr().err


# ------------------------------------------------------------------------------------------------
# best checkpoint and summaries


def test_best_checkpoint_selection_and_first_full_success(tmp_path):
    rows = []
    # step 0: 1/2 success; 100: 2/2, mean dist 0.003; 200: 2/2, mean dist 0.002 (best); 300: 2/2, 0.002 (tie -> 200)
    for step, succ, dists in [(0, (1, 0), (0.002, 0.04)), (100, (1, 1), (0.002, 0.004)),
                              (200, (1, 1), (0.001, 0.003)), (300, (1, 1), (0.003, 0.001))]:
        for t, (s, dd) in enumerate(zip(succ, dists)):
            rows.append(eval_row(step, s, dd, pf=step + t, tv=0.001 * (t + 1), ct=2.0 + t if s else "nan", trial=t))
    r = load_run(make_run(tmp_path / "r", "tcp_vel", 0, [train_row(100, 1, 1.0, 0)], rows, trials=2))
    b = S.best_checkpoint(r)
    assert b["step"] == 200 and b["success_rate"] == 1.0 and b["n_episodes"] == 2
    assert b["final_distance"] == pytest.approx(0.002)
    assert b["peak_force"] == pytest.approx(200.5) and b["torque_variation"] == pytest.approx(0.0015)
    assert b["completion_time"] == pytest.approx(2.5)
    assert b["first_full_success"] == 100
    # a run that never reaches 100 %: completion time over successful episodes only
    r2 = load_run(make_run(tmp_path / "r2", "tcp_vel", 1, [train_row(100, 1, 1.0, 0)],
                           [eval_row(0, 1, 0.002, ct=4.0, trial=0), eval_row(0, 0, 0.03, trial=1)], trials=2))
    b2 = S.best_checkpoint(r2)
    assert b2["first_full_success"] is None and b2["completion_time"] == pytest.approx(4.0)
    s = S.method_summary([r, r2])
    assert s["success_rate"] == pytest.approx((75.0, np.std([100, 50], ddof=1)))
    assert s["final_distance"][0] == pytest.approx((2.0 + 16.0) / 2)
    assert s["first_full_success"] == (100.0, 0.0) and s["n_full_success"] == 1
    table = T.results_table({"tcp_vel": [r, r2]})
    row = next(ln for ln in table.splitlines() if ln.startswith("| TCP-Vel |"))
    assert "| 75.0 ± 35.4 |" in row and "| 9.00 ± 9.90 |" in row and "100 ± 0 (1/2 seeds; others never)" in row
    # no evaluation at all
    r3 = load_run(make_run(tmp_path / "r3", "tcp_vel", 2, [train_row(100, 1, 1.0, 0)]))
    assert S.best_checkpoint(r3) is None


def test_curves_on_hand_written_runs(tmp_path):
    a = load_run(make_run(tmp_path / "a", "apf", 0, [train_row(100, 1, 1.0, 1), train_row(300, 2, 3.0, 1)],
                          [eval_row(0, 0, 0.04), eval_row(300, 1, 0.002)]))
    b = load_run(make_run(tmp_path / "b", "apf", 1, [train_row(100, 1, 3.0, 0), train_row(200, 2, 5.0, 1)],
                          [eval_row(0, 0, 0.02), eval_row(200, 0, 0.01)]))
    grid, m, s, ys = S.return_curves([a, b], window=1, n=3)
    np.testing.assert_allclose(grid, [100, 150, 200])        # common range of both seeds
    np.testing.assert_allclose(ys, [[1.0, 1.5, 2.0], [3.0, 4.0, 5.0]])
    np.testing.assert_allclose(m, [2.0, 2.75, 3.5])
    np.testing.assert_allclose(s, np.std(ys, axis=0, ddof=1))
    grid, m, s, ys = S.cumulative_success_curves([a, b], n=5)
    np.testing.assert_allclose(grid, [0, 50, 100, 150, 200])
    np.testing.assert_allclose(ys, [[0, 0, 1, 1, 1], [0, 0, 0, 0, 1]])
    ec = S.eval_curves([a, b])
    grid, m, _, ys = ec["success_rate"]
    np.testing.assert_allclose(grid, [0, 200])
    np.testing.assert_allclose(ys, [[0, 2 / 3], [0, 0]])      # seed 0 interpolated between 0 and 300
    np.testing.assert_allclose(ec["final_distance"][1], [0.03, (0.04 - 0.038 * 2 / 3 + 0.01) / 2])
    np.testing.assert_allclose(S.smooth(np.array([1.0, 3.0, 5.0, 7.0]), 2), [1.0, 2.0, 4.0, 6.0])
    assert S.mean_std([1.0, float("nan"), 3.0]) == (2.0, pytest.approx(math.sqrt(2)))
    assert S.mean_std([4.0]) == (4.0, 0.0)


def test_motion_vs_best_baseline(tmp_path):
    """Best baseline: highest success among non-apf methods, ties -> lower final distance."""
    def run(action, seed, succ, dist, pf, tv, acc, pl):
        return make_run(tmp_path / f"{action}_s{seed}", action, seed, [train_row(100, 1, 1.0, 0)],
                        [eval_row(0, succ, dist, pf=pf, tv=tv, acc=acc, pl=pl)])

    run("apf", 0, 1, 0.001, pf=6.5, tv=0.001, acc=0.2, pl=0.12)     # best overall, but not a baseline
    run("apf", 1, 1, 0.001, pf=6.5, tv=0.003, acc=0.2, pl=0.12)     # apf means: 6.5, 0.002, 0.2, 0.12
    run("tcp_vel", 0, 1, 0.004, pf=1.0, tv=1.0, acc=1.0, pl=1.0)    # success 100 %, but farther: not best
    run("tcp_pose", 0, 1, 0.002, pf=10.0, tv=0.004, acc=0.25, pl=0.1)
    run("tcp_pose", 1, 1, 0.002, pf=10.0, tv=0.004, acc=0.15, pl=0.1)   # means 10, 0.004, 0.2, 0.1
    run("vices", 0, 0, 0.0005, pf=2.0, tv=2.0, acc=2.0, pl=2.0)     # nearest, but 0 % success
    groups = load([tmp_path])
    assert S.best_baseline(groups) == "tcp_pose"
    table = T.motion_vs_baseline_table(groups)
    assert "Best baseline: **TCP-Pose**" in table
    rows = {ln.split("|")[1].strip(): [c.strip() for c in ln.strip().strip("|").split("|")[1:]]
            for ln in table.splitlines() if ln.startswith("| ") and not ln.startswith("| Method")}
    # columns: peak force, torque variation, path length, RMS acceleration (MOTION_METRICS order)
    assert [k for k, _, _ in S.MOTION_METRICS] == ["peak_force", "torque_variation", "path_length",
                                                    "rms_acceleration"]
    assert rows["PA-RL"] == ["-35 %", "-50 %", "+20 %", "±0 %"]
    assert rows["TCP-Pose"] == ["baseline"] * 4
    assert rows["TCP-Vel"] == ["-90 %", "+24900 %", "+900 %", "+400 %"]
    assert rows["VICES"][0] == "-80 %"
    assert S.relative_change(1.0, 0.0) != S.relative_change(1.0, 0.0)   # nan
    # one baseline: it is the best one whatever its numbers; only apf: no comparison
    groups2 = load([tmp_path / "tcp_vel_s0", tmp_path / "apf_s0"])
    assert S.best_baseline(groups2) == "tcp_vel"
    assert "no comparison" in T.motion_vs_baseline_table(load([tmp_path / "apf_s0"]))
    # results.md carries the table
    out = tmp_path / "out"
    assert report_main([str(tmp_path / n) for n in ("apf_s0", "apf_s1", "tcp_pose_s0", "tcp_pose_s1")]
                       + ["--out", str(out)]) == 0
    md = (out / "results.md").read_text()
    assert "## Motion quality vs best baseline" in md and "| PA-RL | -35 % | -50 % | +20 % | ±0 % |" in md


# ------------------------------------------------------------------------------------------------
# CLI errors and a report without trajectory files


def test_cli_errors_name_the_path(tmp_path, capsys):
    empty = tmp_path / "empty"
    empty.mkdir()
    assert report_main([str(empty), "--out", str(tmp_path / "o")]) == 2
    assert str(empty) in capsys.readouterr().err
    assert report_main([str(tmp_path / "nope"), "--out", str(tmp_path / "o")]) == 2
    assert "nope: no such file" in capsys.readouterr().err
    d = simple_run(tmp_path / "r", "apf", 0)
    write_csv(d / "eval.csv", [h for h in EVAL_HEADER if h != "peak_force"], [])
    assert report_main([str(d), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert str(d / "eval.csv") in err and "peak_force" in err
    # the module entry point exits 2 too
    p = subprocess.run([sys.executable, "-m", "parl.report", str(empty), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=60, cwd=REPO)
    assert p.returncode == 2 and "no run dir" in p.stderr


def test_cli_without_trajectories(tmp_path):
    simple_run(tmp_path / "runs" / "apf_s0", "apf", 0)
    simple_run(tmp_path / "runs" / "vices_s0", "vices", 0)
    out = tmp_path / "out"
    assert report_main([str(tmp_path / "runs"), "--out", str(out)]) == 0
    md = (out / "results.md").read_text()
    assert md.index("| PA-RL |") < md.index("| VICES |")
    assert "trajectory figure skipped" in md and not list(out.glob("trajectories_*.png"))
    for name in ("learning_curves", "endpoint_xy", "task_performance", "motion_quality"):
        assert (out / f"{name}.png").stat().st_size > 10_000


# ------------------------------------------------------------------------------------------------
# real runs


def direct_best(eval_csv: Path) -> dict:
    """Best checkpoint and its means, computed straight from eval.csv with the csv module."""
    by: dict[int, list[dict]] = {}
    with open(eval_csv, newline="") as f:
        for r in csv.DictReader(f):
            by.setdefault(int(r["physics_step"]), []).append(r)

    def succ(r):
        return r["success"] in ("1", "True")

    def key(step):
        rs = by[step]
        return (-sum(map(succ, rs)) / len(rs), sum(float(r["final_distance"]) for r in rs) / len(rs), step)

    step = min(by, key=key)
    rs = by[step]
    out = {"step": step, "success_rate": 100.0 * sum(map(succ, rs)) / len(rs)}
    for k in ("final_distance", "peak_force", "peak_force_filtered", "torque_variation", "rms_acceleration",
              "rms_acceleration_100hz", "path_length"):
        out[k] = sum(float(r[k]) for r in rs) / len(rs)
    out["final_distance"] *= 1000.0
    full = [s for s in sorted(by) if all(map(succ, by[s]))]
    out["first_full"] = full[0] if full else None
    return out


def _check_cell(cell: str, values: list[float]) -> None:
    m, s = (float(x) for x in re.fullmatch(r"\s*(\S+) ± (\S+)\s*", cell).groups())
    assert m == pytest.approx(np.mean(values), rel=5e-3, abs=5e-3 * abs(np.mean(values)) + 1e-12)
    sd = np.std(values, ddof=1)
    assert s == pytest.approx(sd, rel=5e-3, abs=0.006 * max(abs(np.mean(values)), sd) + 1e-12)


@pytest.mark.slow
def test_report_reads_the_columns_training_writes(real_sweep):
    """One CSV schema (parl.csv_schema): a real run's files have exactly the columns the loop
    declares, the report loads all of them, and the hand-written older layout above (without the
    optional columns) lacks only optional ones."""
    from parl.report.load import load_run
    from parl.csv_schema import (EVAL_COLUMNS, OPTIONAL_EVAL_COLUMNS, OPTIONAL_TRAIN_COLUMNS,
                                      TRAIN_COLUMNS)

    run = next(p for p in sorted(real_sweep.iterdir()) if (p / "train.csv").is_file())
    for name, columns in (("train.csv", TRAIN_COLUMNS), ("eval.csv", EVAL_COLUMNS)):
        with open(run / name, newline="") as f:
            assert next(csv.reader(f)) == columns, name
    r = load_run(run)
    assert list(r.train) == TRAIN_COLUMNS and list(r.eval) == EVAL_COLUMNS
    assert set(TRAIN_COLUMNS) - set(TRAIN_HEADER) <= set(OPTIONAL_TRAIN_COLUMNS)
    assert set(EVAL_COLUMNS) - set(EVAL_HEADER) <= set(OPTIONAL_EVAL_COLUMNS)


def test_report_on_real_runs(real_sweep, tmp_path):
    runs = sorted(p for p in real_sweep.iterdir() if (p / "train.csv").is_file())
    assert len(runs) == 2 and [p.name.split(",")[0] for p in runs] == ["action=tcp_vel"] * 2
    assert [p.name.rsplit(",", 1)[1] for p in runs] == ["seed=1", "seed=2"]   # one run dir per job
    out = tmp_path / "report"
    assert report_main([str(real_sweep), "--out", str(out), "--seed", "2"]) == 0
    for name in ("learning_curves", "endpoint_xy", "task_performance", "motion_quality", "trajectories_tcp_vel"):
        assert (out / f"{name}.png").stat().st_size > 10_000, name
        assert f"({name}.png)" in (out / "results.md").read_text()
    md = (out / "results.md").read_text()
    row = next(ln for ln in md.splitlines() if ln.startswith("| TCP-Vel |")).strip("|").split("|")
    head = [h.strip() for h in next(ln for ln in md.splitlines() if ln.startswith("| Method |")).strip("|").split("|")]
    best = [direct_best(p / "eval.csv") for p in runs]
    cols = {"success_rate": "Success rate (%)", "final_distance": "Final distance (mm)", "peak_force": "Peak force (N)",
            "peak_force_filtered": "Peak force, 100 Hz sensor low-pass (N)",
            "torque_variation": "Torque variation (N m)", "rms_acceleration": "RMS acceleration (m/s²)",
            "rms_acceleration_100hz": "RMS acceleration, 100 Hz samples (m/s²)", "path_length": "Path length (m)"}
    for k, title in cols.items():
        _check_cell(row[head.index(title)], [b[k] for b in best])
    if all(b["first_full"] is None for b in best):
        assert row[head.index("First 100 % success (physics step)")].strip() == "never"
    assert row[head.index("Seeds")].strip() == "2" and row[head.index("Budget")].strip() == "2,000 physics steps"
    # per-seed table: each seed's best checkpoint step
    for p, b in zip(runs, best):
        seed = int(p.name.rsplit("seed=", 1)[1])
        line = next(ln for ln in md.splitlines() if ln.startswith(f"| {seed} | ") and str(p.name) in ln)
        assert line.split("|")[2].strip() == f"{b['step']:,}"


@pytest.mark.slow
def test_video_of_best_checkpoint(real_sweep, tmp_path, monkeypatch, capsys):
    """`python -m parl.replay.video`: an MP4 (or, without imageio, a PNG sequence) of one
    deterministic episode of best.pt, or, where offscreen GL is unavailable, exit 3 with one message."""
    run = next(p for p in sorted(real_sweep.iterdir()) if p.name.endswith(",seed=1"))
    assert (run / "best.pt").is_file()
    out = tmp_path / "ep.mp4"
    p = subprocess.run([sys.executable, "-m", "parl.replay.video", str(run), "--checkpoint", "best",
                        "--out", str(out), "--grid-x", "2", "--grid-y", "-2", "--width", "160", "--height", "128",
                        "--fps", "5"],
                       capture_output=True, text=True, timeout=180, cwd=REPO)
    assert "Traceback" not in p.stderr, p.stderr[-3000:]
    if p.returncode == 0:
        frames = out.with_suffix("").parent / (out.stem + "_frames")
        assert (out.is_file() and out.stat().st_size > 1000) or len(list(frames.glob("*.png"))) > 1, p.stdout
        assert "wrote" in p.stdout and "hole offset (+2, -2) mm" in p.stdout
    else:
        assert p.returncode == 3, (p.returncode, p.stderr[-3000:])
        assert "offscreen rendering unavailable" in p.stderr and len(p.stderr.strip().splitlines()) == 1
    from parl.replay.video import main as video_main
    # a run dir without best.pt: exit 2 naming the file, before any rendering
    (tmp_path / "config.yaml").write_text("seed: 0\n")
    assert video_main([str(tmp_path)]) == 2
    assert "best.pt: no such file" in capsys.readouterr().err
    # no usable GL backend: exit 3 with a one-line message (the probe runs in a child process)
    (tmp_path / "best.pt").write_bytes(b"")
    monkeypatch.setenv("MUJOCO_GL", "no_such_backend")
    assert video_main([str(tmp_path)]) == 3
    err = capsys.readouterr().err
    assert "offscreen rendering unavailable" in err and len(err.strip().splitlines()) == 1, err


def test_best_run_of_a_method_across_seeds(tmp_path):
    from parl.report.best import best_run_dir
    tr = [train_row(100, 1, 1.0, 0)]
    # seed 0: 0/1 then 1/1 at 0.004 m; seed 1: 1/1 at 0.002 m (best); seed 2: 0/1; another method better still
    make_run(tmp_path / "s0", "tcp_vel", 0, tr, [eval_row(0, 0, 0.05), eval_row(100, 1, 0.004)])
    make_run(tmp_path / "s1", "tcp_vel", 1, tr, [eval_row(0, 1, 0.002)])
    make_run(tmp_path / "s2", "tcp_vel", 2, tr, [eval_row(0, 0, 0.001)])
    make_run(tmp_path / "a0", "apf", 0, tr, [eval_row(0, 1, 0.0001)])
    make_run(tmp_path / "v0", "vices", 0, tr)                 # not evaluated yet
    path, best = best_run_dir([tmp_path], "tcp_vel")
    assert path == (tmp_path / "s1").resolve() and best["final_distance"] == pytest.approx(0.002)
    assert best_run_dir([tmp_path], "apf")[0] == (tmp_path / "a0").resolve()
    with pytest.raises(ReportError, match="no evaluated vices run"):
        best_run_dir([tmp_path], "vices")


def test_runs_table_from_summaries(tmp_path):
    import json
    from parl.report.load import load
    d = simple_run(tmp_path / "a", "tcp_vel", 3)
    (d / "summary.json").write_text(json.dumps({"physics_steps": 200, "decisions": 13, "updates": 7,
                                                "wall_time_s": 12.4, "interrupted": False,
                                                "versions": {"parl_git_commit": "0123456789abcdef"}}))
    simple_run(tmp_path / "b", "apf", 0)            # still running: no summary.json
    t = T.runs_table(load([tmp_path]))
    assert "| TCP-Vel | 3 | 200 | 13 | 7 | 12 | `0123456789ab` |" in t
    assert "| PA-RL | 0 | 200 (running or interrupted) | - |" in t


def test_results_table_reports_filtered_peak_and_100hz_acceleration(tmp_path):
    """eval.csv written since issue #13 has peak_force_filtered and rms_acceleration_100hz: the
    table shows them in their own labelled columns; older eval.csv (without them) gives n/a."""
    header = EVAL_HEADER + ["peak_force_filtered", "rms_acceleration_100hz"]
    d = make_run(tmp_path / "new", "apf", 0, [train_row(100, 1, 1.0, 1)])
    write_csv(d / "eval.csv", header, [eval_row(100, 1, 0.002, pf=30.0, acc=0.9) + [12.5, 0.25]])
    new = load_run(d)
    old = load_run(simple_run(tmp_path / "old", "tcp_vel", 0))
    table = T.results_table({"apf": [new], "tcp_vel": [old]})
    head = table.splitlines()[0]
    assert "Peak force, 100 Hz sensor low-pass (N)" in head and "RMS acceleration, 100 Hz samples (m/s²)" in head
    cells = [c.strip() for c in next(ln for ln in table.splitlines() if ln.startswith("| PA-RL |")).split("|")[1:-1]]
    cols = [c.strip() for c in head.split("|")[1:-1]]
    assert len(cells) == len(cols)
    assert cells[cols.index("Peak force (N)")] == "30 ± 0"
    assert cells[cols.index("Peak force, 100 Hz sensor low-pass (N)")] == "12.5 ± 0"
    assert cells[cols.index("RMS acceleration (m/s²)")] == "0.9 ± 0"
    assert cells[cols.index("RMS acceleration, 100 Hz samples (m/s²)")] == "0.25 ± 0"
    old_cells = [c.strip() for c in next(ln for ln in table.splitlines() if ln.startswith("| TCP-Vel |")).split("|")[1:-1]]
    assert old_cells[cols.index("Peak force, 100 Hz sensor low-pass (N)")] == "n/a"


def test_variant_dirs_are_reported_as_their_own_methods(tmp_path):
    # an ablation sweep of the same interfaces and seeds: grouped as "<action>+<name>" next to the
    # default runs instead of clashing with them as duplicates
    simple_run(tmp_path / "main" / "apf_s0", "apf", 0)
    simple_run(tmp_path / "main" / "tcp_vel_s0", "tcp_vel", 0)
    simple_run(tmp_path / "abl" / "tcp_vel_s0", "tcp_vel", 0)
    with pytest.raises(ReportError, match="two runs of tcp_vel seed 0"):
        load([tmp_path / "main", tmp_path / "abl"])
    groups = load([tmp_path / "main"], variants={tmp_path / "abl": "shared_reference"})
    assert list(groups) == ["apf", "tcp_vel", "tcp_vel+shared_reference"]
    assert groups["tcp_vel+shared_reference"][0].label == "TCP-Vel (shared_reference)"
    out = tmp_path / "out"
    assert report_main([str(tmp_path / "main"), "--variant", f"{tmp_path / 'abl'}:shared_reference",
                        "--out", str(out), "--bootstrap-reps", "50"]) == 0
    assert "| TCP-Vel (shared_reference) |" in (out / "results.md").read_text()
    assert "TCP-Vel (shared_reference)" in (out / "statistics.md").read_text()
    with pytest.raises(SystemExit):
        report_main([str(tmp_path / "main"), "--variant", "no-colon", "--out", str(out)])


def test_time_split_table_shares_and_ratios(tmp_path):
    import json
    from parl.report.load import load
    d = simple_run(tmp_path / "a", "vices", 1)
    blocks = {"update": 60.0, "collect": 20.0, "eval": 10.0, "rb_extend": 2.0, "rb_sample": 3.0, "checkpoint": 1.0}
    (d / "summary.json").write_text(json.dumps({"physics_steps": 200, "decisions": 13, "updates": 7,
                                                "wall_time_s": 100.0, "time_s": {"blocks": blocks, "other": 4.0}}))
    simple_run(tmp_path / "b", "apf", 0)            # no summary.json: no row
    t = T.time_split_table(load([tmp_path]))
    assert "| VICES | 1 | 0.03 | 60.0 | 20.0 | 10.0 | 5.0 | 5.0 | 0.667 | 0.600 |" in t
    assert "PA-RL" not in t
    assert T.time_split_table(load([tmp_path / "b"])) is None


def test_runs_of_different_presets_are_never_pooled_and_unequal_budgets_are_said_in_each_figure(tmp_path):
    """A smoke run beside a quick one of the same method (the same seed, too) are two methods, one
    per budget, never one pooled curve; methods at different budgets: results.md and the four
    comparison figures say so themselves (a notebook shows the figures without results.md)."""
    from parl.report import figures as F
    from parl.report.load import budget_warnings, load
    simple_run(tmp_path / "runs" / "apf_smoke_s0", "apf", 0, budget=4000)
    simple_run(tmp_path / "runs" / "apf_quick_s0", "apf", 0, budget=5_800_000)
    simple_run(tmp_path / "runs" / "apf_quick_s1", "apf", 1, budget=5_800_000)
    simple_run(tmp_path / "runs" / "vices_s0", "vices", 0, budget=1_500_000)
    simple_run(tmp_path / "runs" / "tcp_vel_s0", "tcp_vel", 0, budget=2_000_000)
    groups = load([tmp_path / "runs"])
    assert list(groups) == ["apf+4,000 physics steps", "apf+5,800,000 physics steps", "tcp_vel", "vices"]
    assert [r.seed for r in groups["apf+5,800,000 physics steps"]] == [0, 1]
    assert groups["apf+4,000 physics steps"][0].label == "PA-RL (4,000 physics steps)"
    warn = budget_warnings(groups)
    assert len(warn) == 1 and warn[0].startswith("methods at different budgets (PA-RL (4,000 physics steps) 4,000")
    assert "TCP-Vel 2,000,000 physics steps" in warn[0]
    fig = F.fig_task_performance(groups)
    assert any("not a comparison at one budget" in t.get_text() for t in fig.texts)
    out = tmp_path / "out"
    assert report_main([str(tmp_path / "runs"), "--out", str(out), "--no-statistics"]) == 0
    md = (out / "results.md").read_text()
    assert "| PA-RL (4,000 physics steps) |" in md and "| PA-RL (5,800,000 physics steps) |" in md
    assert "**Warning: methods at different budgets" in md and "not a comparison at one budget.**" in md
    # seeds at two budgets inside one method (a variant dir holding both): still said
    pooled = {"apf": [r for rs in groups.values() for r in rs if r.action.startswith("apf")]}
    assert budget_warnings(pooled)[0] == "PA-RL: seeds at 2 budgets pooled (4,000 physics steps; 5,800,000 physics steps)"
    # one budget for all: nothing said
    one = {a: [r for r in rs if r.budget == 1000] for a, rs in load([tmp_path / "runs"]).items()}
    assert budget_warnings({a: rs for a, rs in one.items() if rs}) == []
    simple_run(tmp_path / "same" / "apf_s0", "apf", 0)
    simple_run(tmp_path / "same" / "vices_s0", "vices", 0)
    assert budget_warnings(load([tmp_path / "same"])) == []
    assert not any("Warning" in t.get_text() for t in F.fig_task_performance(load([tmp_path / "same"])).texts)


def test_the_figure_titles_fit_a_one_method_figure(tmp_path):
    """endpoint_xy's title was cut off with one method (one panel): every comparison figure's
    suptitle lies inside the figure."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from parl.report import figures as F
    from parl.report.load import load
    simple_run(tmp_path / "runs" / "apf_s0", "apf", 0)
    groups = load([tmp_path / "runs"])
    for make in (F.fig_learning_curves, F.fig_endpoint_scatter, F.fig_task_performance, F.fig_motion_quality):
        fig = make(groups)
        canvas = FigureCanvasAgg(fig)
        canvas.draw()
        box = fig._suptitle.get_window_extent(canvas.get_renderer())
        assert box.x0 >= 0 and box.x1 <= fig.bbox.width, (make.__name__, box.x0, box.x1, fig.bbox.width)
