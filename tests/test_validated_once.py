"""A fresh job's config is validated once: the entry point checks every job of the command line
before Hydra starts (parl.config.check_command_line), and the job Hydra then runs in this process
gets that RunConfig (parl.config.validated) and hands it to training, instead of validating its
own, equal, tree again. A different tree is validated on its own."""
from __future__ import annotations

import sys

import pytest


@pytest.fixture
def counted(monkeypatch):
    import parl.config.validation as config
    calls = []
    original = config.run_config

    def counting(cfg):
        calls.append(cfg)
        return original(cfg)

    monkeypatch.setattr(config, "run_config", counting)
    monkeypatch.setattr(config, "_VALIDATED", {})
    return calls


def test_the_job_trains_the_entry_points_run_config(counted, monkeypatch, tmp_path):
    import parl.main as entry
    got = []
    monkeypatch.setattr(entry, "_run", lambda cfg, run_dir, typed=None: got.append(typed) or 0.0)
    monkeypatch.setattr(sys, "argv", ["parl-train", "experiment=smoke", "action=tcp_vel", "seed=7", "progress=false",
                                      f"hydra.run.dir={tmp_path / 'run'}"])
    entry.main()
    assert len(counted) == 1, "validated more than once"
    assert len(got) == 1 and got[0] is not None and got[0].top.seed == 7
    import parl.config.validation as config
    assert list(config._VALIDATED.values()) == [got[0]]   # the entry point's own object


def test_another_tree_is_validated_on_its_own(counted):
    from parl.config import check_command_line, compose, validated
    assert check_command_line(["experiment=smoke", "action=vices", "seed=3"]) is None and len(counted) == 1
    same = validated(compose(["experiment=smoke", "action=vices", "seed=3"], check=False))
    assert len(counted) == 1 and same.top.seed == 3
    other = validated(compose(["experiment=smoke", "action=vices", "seed=4"], check=False))
    assert len(counted) == 2 and other.top.seed == 4
