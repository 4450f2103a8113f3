"""TorchRL scalar loggers (wandb offline by default, CSV, or none)."""
from __future__ import annotations

import os
from pathlib import Path


class NullLogger:
    def log_scalar(self, name, value, step=None):
        pass


def make_logger(backend: str, run_dir: Path, run_name: str, project: str = "parl", config: dict | None = None):
    if backend == "none":
        return NullLogger()
    if backend == "csv":
        from torchrl.record.loggers import CSVLogger
        return CSVLogger(exp_name=run_name, log_dir=str(run_dir / "logs"))
    if backend == "wandb":
        # Offline: no account, no network. `wandb sync <run>/wandb/offline-run-*` uploads later.
        os.environ.setdefault("WANDB_MODE", "offline")
        os.environ.setdefault("WANDB_SILENT", "true")
        os.environ.setdefault("WANDB_CONSOLE", "off")
        from torchrl.record.loggers import WandbLogger
        logger = WandbLogger(exp_name=run_name, offline=True, save_dir=str(run_dir), project=project,
                             log_env_packages=False, config=config or {})
        return logger
    raise ValueError(f"logger.backend={backend!r}: allowed: wandb, csv, none")
