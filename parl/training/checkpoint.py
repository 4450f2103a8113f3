"""A run dir's checkpoint files: written atomically (to a temporary file, fsync, then renamed over
the old one: a kill during the write leaves the previous checkpoint intact), read back, and turned
into the env and the learner of the run with the checkpoint's weights (parl.export, the report's
video, scripts).

The training loop (parl.training.loop) writes two files, both with the run's resolved config:

  best.pt        {"actor": policy state dict, "physics_step", "eval", "config"} at each evaluation
                 that beats the previous best (parl.evaluation.selection);
  checkpoint.pt  the learner's state_dict entries, "replay_buffer", "counters", "rng", "config":
                 the latest state, for a resume; the one it replaces is kept as checkpoint.prev.pt
                 (a resume reads it only when asked: resume_checkpoint=previous);
  candidates/eval_<physics step>.pt  in the format of best.pt.

Every file holds data only: tensors, dicts, lists, tuples, numbers, strings, None (the config as a
plain dict, the RNG states as tensors and numbers: parl.training.run_state). save_atomic refuses
anything else, and every reader loads with torch.load(weights_only=True), whose unpickler builds
no object the file names: a shared checkpoint cannot run code on the machine that opens it.
Checkpoints written before that (pickled numpy arrays, OmegaConf objects) are converted once by
`python -m parl.training.convert_checkpoint FILE`, for trusted files only.
"""
from __future__ import annotations

import os
import pickle
import shutil
from dataclasses import dataclass
from pathlib import Path

import torch
from omegaconf import OmegaConf

from parl.agents.learner import build_learner
from parl.config_schema import RESUME_CHECKPOINTS
from parl.training.disk import write_atomic

# The checkpoint names of the CLIs (--checkpoint best|last) and the files they read.
CHECKPOINTS = {"best": "best.pt", "last": "checkpoint.pt"}


# The file a checkpoint.pt replaced (save_atomic(..., keep_previous=True)).
PREVIOUS = {"checkpoint.pt": "checkpoint.prev.pt"}
CONVERT_COMMAND = "python -m parl.training.convert_checkpoint"
# Leaf types a checkpoint may hold (what torch.load(weights_only=True) rebuilds without any import).
PLAIN_LEAVES = (torch.Tensor, bool, int, float, str, bytes, type(None), torch.dtype, torch.device, torch.Size)


class CheckpointError(ValueError):
    """A checkpoint (or the config next to it) that gives no policy; the message names the file."""


class UnreadableCheckpoint(CheckpointError):
    """The file is not a complete torch checkpoint (truncated, garbled, not a checkpoint at all)."""


class UnsafeCheckpoint(CheckpointError):
    """The file asks its unpickler for something other than data (an object of a named class or a
    call): refused, never run."""


def check_plain(obj, where: str = "checkpoint") -> None:
    """TypeError naming the first entry that is not data (PLAIN_LEAVES in dicts, lists, tuples)."""
    if isinstance(obj, dict):
        for k, v in obj.items():
            check_plain(k, f"{where} key")
            check_plain(v, f"{where}[{k!r}]")
    elif isinstance(obj, (list, tuple)) and type(obj) in (list, tuple):
        for i, v in enumerate(obj):
            check_plain(v, f"{where}[{i}]")
    elif not isinstance(obj, PLAIN_LEAVES) or (isinstance(obj, torch.Tensor) and type(obj) not in (torch.Tensor, torch.nn.Parameter)):
        raise TypeError(f"{where} is a {type(obj).__module__}.{type(obj).__qualname__}: checkpoints hold only "
                        "tensors, dicts, lists, tuples, numbers, strings and None (loadable with weights_only=True)")


def save_atomic(obj, path: Path, keep_previous: bool = False) -> None:
    """torch.save to a temporary file, fsync, rename over `path`: a kill leaves the old file or the
    new one, never a torn one. keep_previous: the old file stays as PREVIOUS[name] (a hard link made
    before the rename, so `path` itself is complete at every instant)."""
    check_plain(obj, Path(path).name)
    path = Path(path)

    def keep():
        if keep_previous and path.is_file():
            prev = path.with_name(PREVIOUS.get(path.name, path.stem + ".prev" + path.suffix))
            link = prev.with_name(prev.name + ".tmp")
            link.unlink(missing_ok=True)
            try:
                os.link(path, link)
            except OSError:   # a file system without hard links: a copy (not atomic, but prev is only a fallback)
                shutil.copyfile(path, link)
            os.replace(link, prev)

    write_atomic(path, lambda f: torch.save(obj, f), before_replace=keep)


def load(path: Path):
    """The file's contents, read with torch.load(weights_only=True). UnsafeCheckpoint when the file
    names anything but data (nothing it names is imported or called), UnreadableCheckpoint when it
    is not a complete checkpoint; both name the file."""
    path = Path(path)
    with open(path, "rb") as f:   # FileNotFoundError as it is
        head = f.read(2)
    if len(head) == 2 and head[0] == 0x80 and head[1] > 2:
        # torch.save writes a zip (or, in its legacy format, pickle protocol 2): a higher protocol is
        # a plain pickle.dump, which torch's weights-only reader would call garbled
        raise UnreadableCheckpoint(f"{path}: not a torch checkpoint (a plain pickle, protocol {head[1]}; parl "
                                   "writes checkpoints with torch.save); not read")
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as e:
        why = str(e).split("WeightsUnpickler error:")[-1].strip().splitlines()[0]
        if why.startswith(("Unsupported operand", "String is too long", "unsupported persistent id")):
            raise UnreadableCheckpoint(f"{path}: cannot read a checkpoint (garbled: {why})") from None
        raise UnsafeCheckpoint(
            f"{path}: refused: the file holds more than tensors and plain data ({why}); nothing in it was run. "
            f"A checkpoint written by an older parl: convert it once with `{CONVERT_COMMAND} {path}`, "
            "only if you trust where the file came from (conversion unpickles it)") from None
    except FileNotFoundError:
        raise
    except Exception as e:  # noqa: BLE001 - torch raises RuntimeError, EOFError, ... for a torn file
        raise UnreadableCheckpoint(f"{path}: cannot read a checkpoint (truncated or not a torch file: "
                                   f"{type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''})") from None


# Entries every checkpoint.pt the loop writes holds (besides the learner's own).
RESUME_KEYS = ("replay_buffer", "counters", "rng", "config")


def _resume_entries(path: Path) -> dict:
    ck = load(path)
    missing = [k for k in RESUME_KEYS if not (isinstance(ck, dict) and k in ck)]
    if missing:
        raise UnreadableCheckpoint(f"{path}: not a training checkpoint (no {', '.join(missing)})")
    if not isinstance(ck["config"], dict) or not isinstance(ck["counters"], dict):
        raise UnreadableCheckpoint(f"{path}: its config or counters are not dicts")
    return ck


def load_resume_checkpoint(run_dir, which: str = "last", warn=None) -> tuple[dict, Path] | None:
    """(checkpoint dict, its file) a resume of run_dir continues from, None when run_dir holds no
    checkpoint.pt. which="last": checkpoint.pt; which="previous": checkpoint.prev.pt, the one
    checkpoint.pt replaced (the user's explicit choice, `resume_checkpoint=previous`). A file that
    does not read, for any reason (torn, garbled, a foreign pickle, code asked for), is never passed
    over: CheckpointError with the reason; for an unreadable checkpoint.pt, also whether
    checkpoint.prev.pt reads and how to continue from it (not for one that asks for code: the run
    dir was tampered with, and which file to trust is the user's call).
    `warn` is kept for callers that print a message when the previous checkpoint is used."""
    if which not in RESUME_CHECKPOINTS:
        raise CheckpointError(f"resume_checkpoint={which!r}: allowed: {' | '.join(RESUME_CHECKPOINTS)}")
    run_dir = Path(run_dir)
    last = run_dir / CHECKPOINTS["last"]
    prev = run_dir / PREVIOUS[last.name]
    if not last.is_file() and not (which == "previous" and prev.is_file()):
        return None
    if which == "previous":
        if not prev.is_file():
            raise CheckpointError(f"resume_checkpoint=previous: {prev} does not exist (a run keeps one once it "
                                  "checkpointed twice); continue from checkpoint.pt with resume_checkpoint=last")
        ck = _resume_entries(prev)
        if warn is not None:
            warn(f"continuing from the previous checkpoint {prev} ({ck['counters'].get('physics', '?')} physics "
                 "steps; resume_checkpoint=previous)")
        return ck, prev
    try:
        return _resume_entries(last), last
    except UnsafeCheckpoint:
        raise   # the run dir was tampered with: which file to trust is the user's call, not a hint's
    except UnreadableCheckpoint as e:
        raise CheckpointError(f"{e}; {_previous_hint(prev)}") from None


def set_aside_skipped_checkpoint(run_dir, resumed_from: Path) -> Path | None:
    """A run continued from checkpoint.prev.pt: the checkpoint.pt it skipped becomes
    checkpoint.skipped.pt (kept for a look, never read again), so the run's next save does not keep
    that file as its previous one; the returned path, or None when the run continued from
    checkpoint.pt."""
    run_dir = Path(run_dir)
    last = run_dir / CHECKPOINTS["last"]
    if Path(resumed_from).name == last.name or not last.is_file():
        return None
    skipped = run_dir / "checkpoint.skipped.pt"
    os.replace(last, skipped)
    return skipped


def _previous_hint(prev: Path) -> str:
    """What the user can do about an unreadable checkpoint.pt, given whether checkpoint.prev.pt reads."""
    if not prev.is_file():
        return f"no previous checkpoint ({prev.name}): start the run afresh in another run dir"
    try:
        ck = _resume_entries(prev)
    except CheckpointError as e:
        return f"and the previous one does not read either: {e}"
    return (f"the previous checkpoint {prev.name} reads ({ck['counters'].get('physics', '?')} physics steps): "
            "rerun the same command with resume_checkpoint=previous to continue from it "
            "(the work after it is redone)")


def checkpoint_path(run_dir, checkpoint: str = "best") -> Path:
    """The file of ``checkpoint``: 'best' -> <run_dir>/best.pt, 'last' -> <run_dir>/checkpoint.pt,
    anything else is a path to a .pt file."""
    return Path(run_dir) / CHECKPOINTS[checkpoint] if checkpoint in CHECKPOINTS else Path(checkpoint)


def read_checkpoint(run_dir, checkpoint: str = "best"):
    """(config as DictConfig, the checkpoint file's dict, its path) of a run's checkpoint (see
    :func:`checkpoint_path`). The config is the one saved in the checkpoint, else the run's
    config.yaml. CheckpointError naming the file when the checkpoint is missing or unreadable, or
    there is no config."""
    run_dir = Path(run_dir)
    path = checkpoint_path(run_dir, checkpoint)
    if not path.is_file():
        raise CheckpointError(f"{path}: no such checkpoint (best.pt is written at a run's first evaluation, "
                              f"checkpoint.pt at its first save; is {run_dir} a parl run dir?)")
    try:
        ck = load(path)
    except CheckpointError:
        raise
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
    """(env, learner) built as the training loop builds them (parl.config.env_kwargs, the learner
    algo.name / algo.cls names, on the CPU), the env seeded with ``seed``, with the checkpoint's weights: its
    "actor" state dict (best.pt) or, without one, the whole learner state (checkpoint.pt). The
    learner's policy is in eval mode. CheckpointError naming ``path`` when the config builds no env
    or learner, or the weights do not match the networks the config describes."""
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
        except ValueError as e:   # an unknown algo.name, a refused algo.cls, a bad field of the algo group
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
