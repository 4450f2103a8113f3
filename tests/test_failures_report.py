"""parl.replay.failures: the goal-estimate errors it redraws are the ones the evaluation episodes
start with, and its failure rates per error bin come out of eval.csv as they should."""
import csv
from pathlib import Path

import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from parl.replay.failures import estimate_errors_mm, main

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def cfg():
    with initialize_config_dir(config_dir=str(REPO / "conf"), version_base="1.3"):
        return compose("config", overrides=["action=tcp_vel"])


def test_errors_are_the_evaluation_episodes_own(cfg):
    from parl.config import env_kwargs
    from parl.envs.factory import make_env
    from parl.rollout.grid import grid_episode_steps, grid_episodes

    err = estimate_errors_mm(cfg)
    assert err.shape == (27, 2) and np.array_equal(err, estimate_errors_mm(OmegaConf.to_container(cfg)))
    assert 0.5 < np.linalg.norm(err, axis=1).mean() < 5.0      # Table I: a few mm
    env = make_env(**env_kwargs(cfg), seed=0)
    seen = {}
    for k in (0, 13, 26):
        seed, (gx, gy), _ = grid_episodes(list(cfg.eval.grid_mm), cfg.eval.trials, cfg.eval.seed)[k]

        def hook(i, o, a, k=k):        # before decision 0: the state the episode was reset to
            seen.setdefault(k, 1000.0 * (env.base_env.sim.goal_hat - env.base_env.sim.goal)[:2])
        next(grid_episode_steps(env, lambda o: torch.zeros(3), seed, np.array([gx, gy]) / 1000.0, hook))
        np.testing.assert_allclose(seen[k], err[k], atol=1e-9)


def test_failure_rates_by_bin(cfg, tmp_path, capsys):
    from parl.rollout.grid import grid_episodes

    err = np.linalg.norm(estimate_errors_mm(cfg), axis=1)
    run = tmp_path / "sweep" / "run"
    run.mkdir(parents=True)
    (run / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))
    with open(run / "train.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["physics_step", "decision_step", "episode", "return", "success", "final_distance",
                    "endpoint_err_x", "endpoint_err_y"])
        w.writerow([100, 6, 1, 1.0, 0, 0.05, 0.03, 0.04])
    with open(run / "eval.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["physics_step", "decision_step", "grid_x_mm", "grid_y_mm", "trial", "success", "final_distance",
                    "peak_force", "torque_variation", "rms_acceleration", "path_length", "completion_time"])
        for step in (0, 1000, 2000):
            for k, (_, (gx, gy), trial) in enumerate(grid_episodes(list(cfg.eval.grid_mm), cfg.eval.trials,
                                                                   cfg.eval.seed)):
                ok = int(err[k] < 2.0) if step else 0            # first evaluation: all fail
                w.writerow([step, step // 16, gx, gy, trial, ok, 0.002 if ok else 0.02, 5.0, 0.01, 0.1, 0.2,
                            1.0 if ok else "nan"])
    out = tmp_path / "f.md"
    assert main([str(tmp_path / "sweep"), "--last", "2", "--bins", "0,2,3,5", "--out", str(out)]) == 0
    row = next(ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("| TCP-Vel |"))
    cells = [c.strip() for c in row.split("|")[1:-1]]
    n_lo = int((err < 2.0).sum())
    assert cells[2] == "2" and cells[3] == f"{100 * (1 - n_lo / len(err)):.0f} %" and cells[4] == "0 %"
    assert all(c in ("100 %", "-") for c in cells[5:7]) and "100 %" in cells[5:7]
    assert f"0-2 mm {n_lo}," in out.read_text()
    assert main([str(tmp_path / "sweep"), "--bins", "3,2"]) == 2
    assert "--bins='3,2'" in capsys.readouterr().err


def test_rows_are_matched_by_cell_not_order(cfg):
    """eval.csv rows in any order give the same failures; a row outside the grid is refused."""
    import pandas as pd

    from parl.rollout.grid import grid_episodes
    from parl.replay.failures import episode_failures
    from parl.report.load import ReportError

    eps = grid_episodes(list(cfg.eval.grid_mm), cfg.eval.trials, cfg.eval.seed)
    ok = np.arange(len(eps)) % 3 == 0
    ev = pd.DataFrame({"physics_step": 0, "grid_x_mm": [e[1][0] for e in eps],
                       "grid_y_mm": [e[1][1] for e in eps], "trial": [e[2] for e in eps], "success": ok.astype(int)})
    shuffled = ev.iloc[np.random.default_rng(0).permutation(len(ev))].reset_index(drop=True)
    np.testing.assert_array_equal(episode_failures(shuffled, [0], eps)[0], 1.0 - ok)
    bad = ev.copy()
    bad.loc[5, "grid_x_mm"] = 7.0
    with pytest.raises(ReportError, match=r"grid cell \(7.0"):
        episode_failures(bad, [0], eps)
