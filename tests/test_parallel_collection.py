"""algo.num_envs > 1: the Collector drives a ParallelEnv of make_env (one worker process per env);
a real smoke run writes train/eval CSVs shaped like the single-env run's."""
from __future__ import annotations

import csv
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from parl.config import ConfigError, validate
from parl.training.loop import train
from parl.csv_schema import EVAL_COLUMNS, LEARNER_COLUMNS, TRAIN_COLUMNS

ROOT = Path(__file__).resolve().parents[1]


def _cfg(*overrides):
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        return compose("config", overrides=["action=apf", "experiment=smoke", *overrides])


def _rows(path: Path):
    with open(path) as f:
        r = csv.DictReader(f)
        return r.fieldnames, list(r)


def _run(tmp_path: Path, name: str, *overrides):
    cfg = _cfg(*overrides)
    validate(cfg)
    out = tmp_path / name
    out.mkdir()
    (out / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))
    return train(cfg, out), out


def test_parallel_smoke_run_matches_single_env_outputs(tmp_path):
    # APF smoke: 2 s decisions and a 2 s timeout, so every decision ends an episode; 4000 physics
    # steps = 2 decisions = one batch of 2 (one per worker); the loop evaluates at batch boundaries,
    # so eval.every is one batch (4000 steps: a shorter period is refused, parl.config.validate).
    # The single-env path writes exactly TRAIN_COLUMNS / EVAL_COLUMNS with the same counts
    # (tests/test_training.py runs it); one run here keeps the test short on 2 cores.
    s, d = _run(tmp_path, "parallel", "algo.frames_per_batch=2", "algo.num_envs=2",
                "algo.collector_backend=parallel", "eval.every=4000")
    cols, tr = _rows(d / "train.csv")
    assert cols == TRAIN_COLUMNS
    assert len(tr) == s["episodes"] == s["decisions"] == 2
    steps = [int(r["physics_step"]) for r in tr]
    assert steps == sorted(steps) and steps[-1] == s["physics_steps"] >= 4000
    assert [int(r["episode"]) for r in tr] == [1, 2]
    assert [int(r["decision_step"]) for r in tr] == [1, 2]
    cols, ev = _rows(d / "eval.csv")
    assert cols == EVAL_COLUMNS and len(ev) == 1   # one grid position, one trial, one evaluation
    for row in tr + ev:   # learner columns stay empty until the first gradient step
        empty_ok = {"completion_time"} | (set(LEARNER_COLUMNS) if row.get("gradient_step") == "0" else set())
        assert all(v != "" for c, v in row.items() if c not in empty_ok), row
    assert s["sim_errors"] is None and not s["interrupted"]
    assert (d / "checkpoint.pt").is_file() and (d / "best.pt").is_file()


@pytest.mark.parametrize("ov, field", [(["algo.num_envs=3", "algo.frames_per_batch=4"], "algo.num_envs"),
                                       (["algo.num_envs=0"], "algo.num_envs"),
                                       (["algo.collector_backend=ray"], "algo.collector_backend")])
def test_num_envs_validation(ov, field):
    with pytest.raises(ConfigError, match=field):
        validate(_cfg(*ov))
