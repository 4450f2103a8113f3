"""A run dir's checkpoint files: written atomically (to a temporary file, fsync, then renamed over
the old one: a kill during the write leaves the previous checkpoint intact), read back, and turned
into the env and the learner of the run with the checkpoint's weights (parl.export, the report's
video, scripts).

The training loop (parl.training.loop) writes two files, both with the run's resolved config:

  best.pt        {"actor": policy state dict, "physics_step", "eval", "config"} at each evaluation
                 that beats the previous best (parl.evaluation.selection);
  checkpoint.pt  the learner's state_dict entries, "replay_buffer", "counters", "config": the
                 latest state, for a resume.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import torch

# The checkpoint names of the CLIs (--checkpoint best|last) and the files they read.
CHECKPOINTS = {"best": "best.pt", "last": "checkpoint.pt"}


class CheckpointError(ValueError):
    """A checkpoint (or the config next to it) that gives no policy; the message names the file."""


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


def checkpoint_path(run_dir, checkpoint: str = "best") -> Path:
    """The file of ``checkpoint``: 'best' -> <run_dir>/best.pt, 'last' -> <run_dir>/checkpoint.pt,
    anything else is a path to a .pt file."""
    return Path(run_dir) / CHECKPOINTS[checkpoint] if checkpoint in CHECKPOINTS else Path(checkpoint)


def read_checkpoint(run_dir, checkpoint: str = "best"):
    """(config as DictConfig, the checkpoint file's dict, its path) of a run's checkpoint (see
    :func:`checkpoint_path`). The config is the one saved in the checkpoint, else the run's
    config.yaml. CheckpointError naming the file when the checkpoint is missing or unreadable, or
    there is no config."""
    from omegaconf import OmegaConf

    run_dir = Path(run_dir)
    path = checkpoint_path(run_dir, checkpoint)
    if not path.is_file():
        raise CheckpointError(f"{path}: no such checkpoint (best.pt is written at a run's first evaluation, "
                              f"checkpoint.pt at its first save; is {run_dir} a parl run dir?)")
    try:
        ck = load(path)
    except Exception as e:  # noqa: BLE001 - any unreadable file is an input problem
        raise CheckpointError(f"{path}: cannot read a checkpoint: {e}") from e
    if not isinstance(ck, dict):
        raise CheckpointError(f"{path}: not a parl checkpoint (holds a {type(ck).__name__}, not a dict)")
    cfg_path = run_dir / "config.yaml"
    if "config" in ck:
        cfg = OmegaConf.create(ck["config"])
    elif cfg_path.is_file():
        try:
            cfg = OmegaConf.load(cfg_path)
        except Exception as e:  # noqa: BLE001
            raise CheckpointError(f"{cfg_path}: cannot read the run's config: {e}") from e
    else:
        raise CheckpointError(f"{cfg_path}: no such file, and {path} holds no config (is {run_dir} a parl run dir?)")
    return cfg, ck, path


def build_policy(cfg, ck: dict, path="checkpoint", seed: int | None = None):
    """(env, learner) built as the training loop builds them (parl.config.env_kwargs, conf/algo
    `_target_`, on the CPU), the env seeded with ``seed``, with the checkpoint's weights: its
    "actor" state dict (best.pt) or, without one, the whole learner state (checkpoint.pt). The
    learner's policy is in eval mode. CheckpointError naming ``path`` when the config builds no env
    or learner, or the weights do not match the networks the config describes."""
    from parl.agents.learner import build_learner
    from parl.config import env_kwargs
    from parl.envs.factory import make_env

    try:
        kw = env_kwargs(cfg)
    except Exception as e:  # noqa: BLE001 - ConfigError, or a field an old config lacks
        raise CheckpointError(f"{path}: the run's config builds no env: {e}") from e
    env = make_env(**kw, seed=seed)
    try:
        try:
            learner = build_learner(cfg.algo, env, "cpu")
        except ValueError as e:   # an unknown algo._target_, a bad field of the algo group
            raise CheckpointError(f"{path}: the run's config builds no learner: {e}") from e
        what = "actor state dict" if "actor" in ck else "learner state"
        try:
            if "actor" in ck:
                learner.policy.load_state_dict(ck["actor"])
            else:
                learner.load_state_dict(ck)
        except KeyError as e:
            raise CheckpointError(f"{path}: neither an actor state dict ('actor') nor a learner state "
                                  f"(no {e})") from e
        except (RuntimeError, TypeError, ValueError) as e:
            raise CheckpointError(f"{path}: its {what} does not match the networks of the run's config: {e}") from e
    except Exception:
        env.close()
        raise
    learner.policy.eval()
    return env, learner


@dataclass
class RunPolicy:
    """A run's policy rebuilt from one of its checkpoints (:func:`load_run_policy`)."""

    env: object          # the TorchRL env of parl.envs.factory.make_env
    learner: object      # parl.agents.learner.Learner
    cfg: object          # the run's config (DictConfig)
    ck: dict             # the checkpoint file's dict
    path: Path           # the checkpoint file

    @property
    def actor(self):
        """The learner's TorchRL policy (observation -> action), in eval mode."""
        return self.learner.policy


def load_run_policy(run_dir, checkpoint: str = "best", seed: int | None = None) -> RunPolicy:
    """Run dir + checkpoint ('best', 'last' or a path to a .pt file) -> env, learner with the
    checkpoint's weights, config and checkpoint dict: :func:`read_checkpoint`, then
    :func:`build_policy`. Errors: CheckpointError (a ValueError) naming the file."""
    cfg, ck, path = read_checkpoint(run_dir, checkpoint)
    env, learner = build_policy(cfg, ck, path, seed=seed)
    return RunPolicy(env, learner, cfg, ck, path)
