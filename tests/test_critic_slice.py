"""parl.replay.probe (the evaluation episode with a per-decision hook) and scripts/critic_slice.py."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "critic_slice.py"


def first_run(sweep: Path) -> Path:
    return next(p for p in sorted(sweep.iterdir()) if (p / "checkpoint.pt").is_file())


def test_probe_without_hook_replays_the_evaluation_episode_and_a_hook_steers_it(real_sweep):
    from parl.rollout.grid import run_grid_episode
    from parl.replay.probe import probe_rollout
    from parl.training.checkpoint import load_run_policy

    torch.set_num_threads(1)
    rp = load_run_policy(first_run(real_sweep), "last")
    _, ret = run_grid_episode(rp.env, rp.learner.deterministic_policy(), 5, np.array([0.01, -0.02]))
    rewards, _ = probe_rollout(rp, 5, (10.0, -20.0))
    assert rewards.sum() == pytest.approx(ret, rel=1e-6)

    seen = []

    def push_up(k, o, a):
        seen.append(k)
        up = a.clone()
        up[..., 2] = 1.0          # normalized z command fully up: away from the hole
        return up

    forced, term = probe_rollout(rp, 5, (10.0, -20.0), push_up)
    assert seen == list(range(len(forced))) and not term
    assert forced.sum() < rewards.sum()       # moving away from the goal pays less


@pytest.mark.long
def test_critic_slice_prints_one_row_per_decision_and_axis(real_sweep):
    run = first_run(real_sweep)
    p = subprocess.run([sys.executable, str(SCRIPT), str(run), "--episodes", "0", "--at", "0,10,100000",
                        "--points", "5"], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert p.returncode == 0, p.stderr[-3000:]
    rows = [ln.split("|")[1:-1] for ln in p.stdout.splitlines() if ln.startswith("| ") and ln.split("|")[1].strip().isdigit()]
    assert len(rows) == 2 * 3              # the smoke grid's one episode: decisions 0, 10 x 3 tcp_vel axes
    for cells in rows:
        q = [float(v) for v in cells[8].split()]
        assert len(q) == 5 and all(np.isfinite(q))
        assert int(cells[1]) in (0, 10) and abs(float(cells[6])) <= 1.0
        assert np.isfinite(float(cells[7].replace(",", "")))
    assert p.stdout.count("ended before decision(s) 100000") == 1
    for bad, field in ((["--points", "1"], "--points=1"), (["--episodes", "99"], "--episodes=99"),
                       (["--at", "x"], "--at='x'")):
        b = subprocess.run([sys.executable, str(SCRIPT), str(run), *bad], capture_output=True, text=True,
                           timeout=300, cwd=ROOT)
        assert b.returncode == 2 and field in b.stderr, (bad, b.stderr[-500:])


@pytest.mark.long
def test_peak_force_events_reports_the_trajectory_peak(real_sweep):
    """scripts/peak_force_events.py: the reported peak is the trajectory's largest |F|, located
    where the trajectory has it; bad --episodes exits 2."""
    sys.path.insert(0, str(ROOT / "scripts"))
    try:
        from peak_force_events import peak_event
    finally:
        sys.path.pop(0)
    t = np.arange(5) * 0.001
    force = np.zeros((5, 6))
    force[3, :3] = [3.0, 4.0, 0.0]          # |F| = 5 N at tick 3
    vel = np.zeros((5, 3))
    vel[0] = [0.0, 0.0, -0.03]              # 30 mm/s 10 ms before: clipped to the first tick
    traj = {"t": t, "force": force, "pos": np.tile([0.0, 0.0, 0.02], (5, 1)), "vel": vel,
            "goal": np.zeros(3), "success": False}
    p = peak_event(traj, 0.001)
    assert p["tick"] == 3 and p["peak_N"] == pytest.approx(5.0) and p["speed_before_mm_s"] == pytest.approx(30.0)
    assert np.allclose(p["tip_minus_goal_mm"], [0.0, 0.0, 20.0])
    run = first_run(real_sweep)
    ok = subprocess.run([sys.executable, str(ROOT / "scripts/peak_force_events.py"), str(run), "--checkpoint", "last",
                         "--episodes", "0"], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert ok.returncode == 0, ok.stderr[-2000:]
    assert "| 0 | " in ok.stdout
    bad = subprocess.run([sys.executable, str(ROOT / "scripts/peak_force_events.py"), str(run), "--episodes", "99"],
                         capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert bad.returncode == 2 and "allowed: comma-separated integers 0 to" in bad.stderr
