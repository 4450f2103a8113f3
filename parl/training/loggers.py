"""Scalar loggers from TorchRL's get_logger (conf/logger: wandb offline by default, csv, tensorboard, none).
train.csv and eval.csv are written by the loop whatever the logger (parl.training.csv_rows)."""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from parl.config_fields import setting

BACKENDS = ("wandb", "csv", "tensorboard", "none")
WANDB_MODES = ("offline", "online")


@dataclass
class LoggerConfig:
    """The `logger` group (conf/logger/<backend>.yaml picks the backend)."""
    backend: str = setting("wandb", "scalar logger: wandb (offline) | csv | tensorboard | none; "
                           "train.csv and eval.csv are written whatever it is", choices=BACKENDS)
    project: str = setting("parl", "wandb project name")
    mode: str = setting("offline", "wandb: offline (files under <run>/wandb, no network) | online", choices=WANDB_MODES)


class NullLogger:
    """logger.backend=none: scalars are dropped."""

    def log_scalar(self, name, value, step=None):
        pass


def make_logger(logger_cfg, run_dir: Path, run_name: str, config: dict | None = None):
    """The `logger` group's logger for a run: csv under <run>/logs, tensorboard event files under
    <run>/tensorboard/<run_name> (`tensorboard --logdir <run or sweep dir>`), wandb under <run>/wandb."""
    backend = str(logger_cfg.backend)
    if backend not in BACKENDS:
        raise ValueError(f"logger.backend={backend!r}: allowed: {', '.join(BACKENDS)}")
    if backend == "none":
        return NullLogger()
    from torchrl.record.loggers import get_logger

    if backend == "csv":
        return get_logger("csv", logger_name=str(Path(run_dir) / "logs"), experiment_name=run_name)
    if backend == "tensorboard":
        return get_logger("tensorboard", logger_name=str(Path(run_dir) / "tensorboard"), experiment_name=run_name)
    mode = logger_cfg.mode
    if mode not in WANDB_MODES:
        raise ValueError(f"logger.mode={mode!r}: allowed: {', '.join(WANDB_MODES)}")
    # offline: no account, no network; `wandb sync <run>/wandb/offline-run-*` uploads later.
    os.environ.setdefault("WANDB_MODE", mode)
    os.environ.setdefault("WANDB_SILENT", "true")
    os.environ.setdefault("WANDB_CONSOLE", "off")
    return get_logger("wandb", logger_name=str(run_dir), experiment_name=run_name,
                      wandb_kwargs={"offline": mode == "offline", "project": logger_cfg.project,
                                    "log_env_packages": False, "config": config or {}})
