"""Atomic checkpoints: write to a temporary file, fsync, then rename over the old one. A kill
during the write leaves the previous checkpoint intact."""
from __future__ import annotations

import os
from pathlib import Path

import torch


def save_atomic(obj, path: Path) -> None:
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        torch.save(obj, f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def load(path: Path):
    return torch.load(Path(path), map_location="cpu", weights_only=False)
