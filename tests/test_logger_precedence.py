"""An explicitly chosen logger is never overridden by a preset: presets pick the logger group
(`override /logger: ...` in their defaults list, which the command line beats), never its fields."""
from __future__ import annotations

from pathlib import Path

import pytest
from omegaconf import OmegaConf

from parl.config import compose
from parl.paths import CONF_DIR

PRESETS = sorted(p.stem for p in (Path(CONF_DIR) / "experiment").glob("*.yaml"))
LOGGERS = sorted(p.stem for p in (Path(CONF_DIR) / "logger").glob("*.yaml"))


def test_smoke_runs_without_a_logger_unless_one_is_asked_for():
    assert compose(["experiment=smoke"], check=False).logger.backend == "none"
    assert compose(["experiment=smoke", "logger=wandb"], check=False).logger.backend == "wandb"
    assert compose(["debug=default", "logger=csv"], check=False).logger.backend == "csv"


@pytest.mark.parametrize("preset", PRESETS)
def test_no_preset_sets_logger_fields(preset):
    """A `logger:` key in a preset would beat the command line's logger=<name>."""
    assert "logger" not in OmegaConf.load(Path(CONF_DIR) / "experiment" / f"{preset}.yaml"), preset


@pytest.mark.parametrize("logger", LOGGERS)
@pytest.mark.parametrize("preset", ["smoke", "quick", "equal_time", "paper"])
def test_an_explicit_logger_wins_over_the_preset(preset, logger):
    cfg = compose([f"experiment={preset}", f"logger={logger}"], check=False)
    # the group file sets its backend, or keeps LoggerConfig's default (wandb)
    assert cfg.logger.backend == OmegaConf.load(Path(CONF_DIR) / "logger" / f"{logger}.yaml").get("backend", "wandb") \
        == logger


def test_tensorboard_logger_writes_readable_event_files(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    from parl.training.loggers import make_logger
    cfg = compose(["experiment=smoke", "logger=tensorboard"], check=False)
    log = make_logger(cfg.logger, tmp_path, "apf_s0")
    for step, v in enumerate([0.5, 0.25, 1.0]):
        log.log_scalar("eval/success_rate", v, step=step * 1000)
    log.experiment.flush()
    acc = EventAccumulator(str(tmp_path / "tensorboard" / "apf_s0"))
    acc.Reload()
    got = [(e.step, e.value) for e in acc.Scalars("eval/success_rate")]
    assert got == [(0, 0.5), (1000, 0.25), (2000, 1.0)]
