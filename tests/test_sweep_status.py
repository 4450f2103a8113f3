"""parl.report.status: the integrity checks of a run's CSVs fire on a gap, a duplicate and an
incomplete or repeated evaluation, and pass a whole run (synthetic run dirs, no training)."""
from __future__ import annotations

import csv
import json

import pytest

from parl.report import status

GRID = [-50.0, 0.0, 50.0]


def write_run(d, episodes, checkpoints, finished=False, drop_eval_row=False):
    d.mkdir(parents=True)
    (d / "config.yaml").write_text(
        "budget: {unit: physics_steps, amount: 1000000}\n"
        f"eval: {{grid_mm: {GRID}, trials: 3, every: 250000, at_start: true}}\n"
        "env: {task: {timeout: 20.0}}\n")
    with (d / "train.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["physics_step", "decision_step", "gradient_step", "episode", "wall_time"])
        for i, e in enumerate(episodes):
            w.writerow([20000 * (i + 1), 1250 * (i + 1), 1000 * i, e, 10.0 * i])
    with (d / "eval.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["physics_step", "decision_step", "gradient_step", "grid_x_mm", "grid_y_mm", "trial", "success"])
        for s in checkpoints:
            cells = [(x, y, t) for x in GRID for y in GRID for t in range(3)]
            for x, y, t in cells[:-1] if drop_eval_row else cells:
                w.writerow([s, s // 16, s // 20, x, y, t, 1])
    if finished:
        (d / "summary.json").write_text(json.dumps({"finished": True, "physics_steps": 1000000, "decisions": 62500,
                                                    "updates": 50000, "wall_time_s": 100.0}))
    return d


def test_a_whole_run_passes(tmp_path):
    d = write_run(tmp_path / "ok", episodes=range(1, 26), checkpoints=[0, 250000, 500000])
    s = status.run_status(d)
    assert s.problems == [] and s.evaluations == 3 and s.progress == 500000
    assert status.main([str(tmp_path)]) == 0


@pytest.mark.parametrize("episodes, needle", [([1, 2, 4, 5], "gap"), ([1, 2, 2, 3], "duplicate")])
def test_train_gap_and_duplicate(tmp_path, episodes, needle):
    s = status.run_status(write_run(tmp_path / "r", episodes=episodes, checkpoints=[0]))
    assert any(needle in p for p in s.problems)


def test_eval_incomplete_repeated_or_missing_checkpoints(tmp_path):
    s = status.run_status(write_run(tmp_path / "a", episodes=range(1, 26), checkpoints=[0, 250000], drop_eval_row=True))
    assert any("has 26 episodes" in p for p in s.problems)
    s = status.run_status(write_run(tmp_path / "b", episodes=range(1, 26), checkpoints=[0, 250000, 0]))
    assert any("appears twice" in p for p in s.problems)
    # progress 500k with at_start: 3 evaluations expected, 2 written
    s = status.run_status(write_run(tmp_path / "c", episodes=range(1, 26), checkpoints=[0, 500000]))
    assert any("expects 3" in p for p in s.problems)
    assert status.main([str(tmp_path)]) == 1


def test_finished_run_counts_from_summary(tmp_path):
    d = write_run(tmp_path / "f", episodes=range(1, 26), checkpoints=[0, 250000, 500000, 750000, 1000000], finished=True)
    s = status.run_status(d)
    assert s.finished and s.progress == 1000000 and s.problems == []


def test_not_a_sweep_dir(tmp_path, capsys):
    assert status.main([str(tmp_path / "missing")]) == 2
    assert status.main([str(tmp_path)]) == 2
    assert "no run dirs" in capsys.readouterr().err


def _eval_rows(succ_ret):
    return [{"physics_step": str(k * 1000), "success": str(int(i < round(s * 27))), "return": str(r)}
            for k, (s, r) in enumerate(succ_ret) for i in range(27)]


def test_success_collapse_warns_only_when_success_falls_while_return_rises():
    assert status.success_collapse(_eval_rows([(0.0, 50), (0.7, 3600), (0.0, 6000)])) is not None
    assert status.success_collapse(_eval_rows([(0.0, 50), (0.7, 3600), (0.0, 2000)])) is None   # return fell too
    assert status.success_collapse(_eval_rows([(0.0, 50), (0.7, 3600), (0.6, 6000)])) is None   # success held
    assert status.success_collapse(_eval_rows([(0.0, 50), (0.15, 3600), (0.0, 6000)])) is None  # never learned
    assert status.success_collapse(_eval_rows([(0.7, 3600)])) is None
    # absorbing success: the logged return says nothing about the incentive, any collapse warns
    w = status.success_collapse(_eval_rows([(0.0, 50), (0.7, 3600), (0.0, 2000)]), success_value="absorbing")
    assert w is not None and "absorbing" in w and "return rose" not in w
    assert status.success_collapse(_eval_rows([(0.0, 50), (0.7, 3600), (0.6, 2000)]), success_value="absorbing") is None


def test_success_collapse_flags_the_run_that_found_it():
    """The second equal-time sweep's TCP-Vel seed 1 (docs/design.md, "Success value"): 19/27 at
    3.75x10^6 physics steps, 0/27 at the end with a higher return; its seed 0 never learned."""
    from pathlib import Path
    base = Path(__file__).resolve().parents[1] / "docs" / "results" / "equal_time" / "terminal_success"
    w = status.success_collapse(status._rows(base / "tcp_vel_s1" / "eval.csv"))
    assert w is not None and "3,750,039" in w
    assert status.success_collapse(status._rows(base / "tcp_vel_s0" / "eval.csv")) is None


def test_time_left_uses_the_recent_pace():
    rows = lambda pts: [{"wall_time": t, "physics_step": p} for t, p in pts]   # noqa: E731
    # 100 steps/s over the last half hour; the faster start (250 steps/s) does not count
    train = rows([(0, 0), (1000, 250000), (2200, 250000), (4000, 430000)])
    assert status.time_left(train, "physics_step", 1_000_000) == pytest.approx((1_000_000 - 430000) / 100.0)
    assert status.time_left(train[:1], "physics_step", 1_000_000) is None
    assert status.time_left(rows([(5, 10), (5, 10)]), "physics_step", 100) is None


def test_unfinished_run_shows_time_left_finished_does_not(tmp_path, capsys):
    write_run(tmp_path / "sw" / "a", episodes=range(1, 26), checkpoints=[0, 250000])
    write_run(tmp_path / "sw" / "b", episodes=range(1, 51), checkpoints=[0, 250000, 500000, 750000, 1000000],
              finished=True)
    status.main([str(tmp_path / "sw")])
    out = capsys.readouterr().out
    # run a: 20000 physics steps per 10 s of wall clock, 500,000 steps at 240 s -> 500,000 / 2000 = 250 s left
    assert "| a | 50.0 % of 1,000,000 physics_steps | 31,250 | 24,000 | 0.07 h | 0.07 h |" in out
    assert "| b | 100.0 % of 1,000,000 physics_steps | 62,500 | 50,000 | 0.03 h | - |" in out
