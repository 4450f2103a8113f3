"""parl.report.contact_rhythm: how a policy holds its contact, from an evaluation's saved
trajectories (a tapping press against a held one), on samples whose figures are known."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
import yaml

from parl.report.contact_rhythm import rhythm


def tapping(n_blocks=10, on=8.0, block=5, dt=0.01):
    """One episode of n_blocks x (block samples off, block samples at `on` N along z)."""
    f = np.zeros((2 * block * n_blocks, 3))
    for k in range(n_blocks):
        f[(2 * k + 1) * block:(2 * k + 2) * block, 2] = on
    return f, dt * np.arange(len(f))


def test_a_tap_breaks_contact_at_the_end_of_each_press_and_an_episode_end_is_no_break():
    f, t = tapping()
    held, t_held = np.zeros((100, 3)), 0.01 * np.arange(100)
    held[:, 2] = 9.0
    force = np.vstack([f, held])
    episode = np.r_[np.zeros(len(f), int), np.ones(100, int)]
    r = rhythm(force, episode, np.r_[t, t_held], contact=2.0, band=(6.0, 12.0))
    # 10 presses of 5 samples in episode 0, the last at its end (no break), then 100 samples held
    assert r["episodes"] == 2 and r["sample_s"] == pytest.approx(0.01)
    assert r["in_contact"] == pytest.approx(150 / 200)
    assert r["breaks_per_s"] == pytest.approx(9 / (150 * 0.01))
    assert r["in_band"] == 1.0 and r["over_band"] == 0.0 and r["median_dF"] == 0.0
    alone = rhythm(held, np.zeros(100, int), t_held, contact=2.0)
    assert alone["breaks_per_s"] == 0.0 and "in_band" not in alone


def test_the_default_threshold_reads_no_contact_in_the_sensor_noise_alone():
    """Table I's 0.2 N per axis: |F| of the noise alone passes 0.5 N in about one sample in ten
    (each a false break), and never 2 N."""
    noise = np.random.default_rng(0).normal(0.0, 0.2, (20000, 3))
    ep, t = np.zeros(20000, int), 0.01 * np.arange(20000)
    assert 0.05 < rhythm(noise, ep, t, contact=0.5)["in_contact"] < 0.15
    free = rhythm(noise, ep, t, contact=2.0)
    assert free["in_contact"] == 0.0 and np.isnan(free["breaks_per_s"])


def write_run(d, force, step=250000, band=True, heldout=True):
    d.mkdir(parents=True)
    task = {"name": "surface_following", "force_low": 6.0, "force_high": 12.0} if band else {"name": "peg_in_hole"}
    (d / "config.yaml").write_text(yaml.safe_dump({"env": {"task": task}, "seed": 0}))
    (d / "trajectories").mkdir()
    np.savez(d / "trajectories" / f"eval_{step:09d}.npz", force=force, episode=np.zeros(len(force), np.int32),
             t=0.01 * np.arange(len(force)))
    if heldout:
        (d / "heldout.json").write_text(json.dumps({"picks": {"selected": {"physics_step": step}}}))


def cli(*args):
    return subprocess.run([sys.executable, "-m", "parl.report.contact_rhythm", *map(str, args)],
                          capture_output=True, text=True, timeout=120)


def test_the_command_reads_each_runs_checkpoint_and_band_and_refuses_bad_input(tmp_path):
    f, _ = tapping()
    write_run(tmp_path / "tapping", f)                                   # held-out selected step, task band
    write_run(tmp_path / "no_band", f, step=500000, band=False, heldout=False)   # last evaluation, no band
    p = cli(tmp_path / "tapping", tmp_path / "no_band")
    assert p.returncode == 0, p.stderr
    rows = [line for line in p.stdout.splitlines() if line.startswith("| tapping") or line.startswith("| no_band")]
    assert rows[0].split(" | ")[1:] == ["250,000", "1", "10", "50.0%", "100.0% (6-12 N)", "0.0%", "18.00", "0.00 |"]
    assert rows[1].split(" | ")[1:6] == ["500,000", "1", "10", "50.0%", "n/a"]
    assert "18.00" in cli(tmp_path / "no_band", "--band", "6,12").stdout
    for args, says in [(["--band", "12,6"], "--band='12,6': allowed: LOW,HIGH"),
                       (["--contact", "0"], "--contact=0.0: allowed: > 0 N"),
                       (["--step", "7"], "no trajectory file for checkpoint 7")]:
        p = cli(tmp_path / "tapping", *args)
        assert p.returncode == 2 and says in p.stderr and "Traceback" not in p.stderr, p.stderr
    p = cli(tmp_path / "nothing")
    assert p.returncode == 2 and "no trajectories/eval_*.npz" in p.stderr and "Traceback" not in p.stderr
