"""The policy a replay tool runs, from a checkpoint or from an exported policy.

    rp = open_policy(weights, run_dir, seed=seed)   # weights: a checkpoint or an export dir
    try:
        evaluate(rp.env, rp.policy, ...)
    finally:
        rp.close()

`weights` is either a checkpoint of the run ('best', 'last' or the path of a .pt file:
parl.training.checkpoint.load_run_policy, as training evaluates it) or a directory written by
parl.export (policy.json + policy.safetensors, e.g. a committed run record's export_selected/).
An export is read as data only (parl.deploy.runtime.load_artifact: JSON, raw float32 weights, an
architecture built from a fixed set of layer kinds); nothing in it is unpickled. Its env is built
from the run config the export carries (policy.json "run_config", the checkpoint's config),
exactly as the checkpoint path builds it (parl.training.checkpoint.build_policy: env_kwargs, the
same seed). Both give the same plain module: the learner's `deterministic_policy()`, which the
exporter checked against the TorchRL actor, so the episodes are the same.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from omegaconf import OmegaConf

from parl.config import env_kwargs, upgrade_config
from parl.deploy.runtime import SPEC_FILE, load_artifact, load_spec
from parl.envs.factory import make_env
from parl.training.checkpoint import load_run_policy


class PolicySourceError(ValueError):
    """Weights that cannot be replayed; the message names the file."""


@dataclass
class ReplayPolicy:
    """An env and the deterministic policy module that drives it (observation -> normalized action)."""

    env: object            # the TorchRL env of parl.envs.factory.make_env
    policy: object         # torch.nn.Module, observation (B, D) float32 -> action (B, A)
    cfg: object            # the run's config (DictConfig)
    path: Path             # the checkpoint file or the export dir
    physics_step: int | None   # where in training the weights were taken (None: unknown)

    def close(self) -> None:
        self.env.close()


def is_export(weights) -> bool:
    """Whether `weights` names an exported policy dir (it holds policy.json)."""
    p = Path(str(weights))
    return p.is_dir() and (p / SPEC_FILE).is_file()


def export_config(export_dir):
    """The run config an export was written from (policy.json "run_config"), as a DictConfig."""
    spec = load_spec(export_dir)
    rc = spec.get("run_config")
    if not isinstance(rc, dict):
        raise PolicySourceError(f"{Path(export_dir) / SPEC_FILE}: run_config missing (re-export the run: "
                                "python -m parl.export <run dir>)")
    return upgrade_config(OmegaConf.create(rc))


def config_difference(a, b, where: str = "") -> str:
    """The first dotted key where two plain configs differ ("" if they are equal)."""
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b), key=str):
            if k not in a or k not in b:
                return f"{where}{k}"
            d = config_difference(a[k], b[k], f"{where}{k}.")
            if d:
                return d
        return ""
    return "" if a == b else where.rstrip(".")


# How a run was continued, not what it trained: an export written before a resume (or before the
# field existed) may lack them while config.yaml has them.
RESUME_KEYS = ("resume", "resume_allow")


def check_same_config(export_dir, run_dir) -> None:
    """Refuse an export whose run config is not the run dir's config.yaml (mixed-up files); the
    resume bookkeeping (RESUME_KEYS) is not compared."""
    f = Path(run_dir) / "config.yaml"
    if not f.is_file():
        return
    ours = OmegaConf.to_container(export_config(export_dir), resolve=True)
    theirs = OmegaConf.to_container(upgrade_config(OmegaConf.load(f)), resolve=True)
    for c in (ours, theirs):
        for k in RESUME_KEYS:
            c.pop(k, None)
    diff = config_difference(ours, theirs)
    if diff:
        raise PolicySourceError(f"{Path(export_dir) / 'policy.json'}: run_config.{diff} differs from {f}; "
                                "the export is not this run's")


def open_policy(weights, run_dir=None, seed: int | None = None) -> ReplayPolicy:
    """The env (seeded with `seed`) and the deterministic policy of `weights` (see the module doc).
    A checkpoint needs its `run_dir`; an export needs none (with one, its config.yaml must be the
    export's run config). PolicySourceError / CheckpointError (ValueErrors) name the file."""
    if is_export(weights):
        return _open_export(Path(str(weights)), run_dir, seed)
    if run_dir is None:
        raise PolicySourceError(f"{weights}: neither an export dir (no policy.json there) nor a checkpoint "
                                "with its run dir")

    rp = load_run_policy(run_dir, str(weights), seed=seed)
    ck = rp.ck
    step = ck.get("physics_step") if "actor" in ck else ck.get("counters", {}).get("physics")
    return ReplayPolicy(rp.env, rp.learner.deterministic_policy(), rp.cfg, rp.path,
                        None if step is None else int(step))


def _open_export(export_dir: Path, run_dir, seed) -> ReplayPolicy:
    if run_dir is not None:
        check_same_config(export_dir, run_dir)
    try:
        spec, module = load_artifact(export_dir)
    except (ValueError, KeyError, FileNotFoundError) as e:
        raise PolicySourceError(f"{export_dir}: {e}") from None
    cfg = export_config(export_dir)
    env = make_env(**env_kwargs(cfg), seed=seed)
    try:
        obs_dim = int(env.observation_spec["observation"].shape[-1])
        if obs_dim != spec["policy"]["input_dim"]:
            raise PolicySourceError(f"{export_dir / 'policy.json'}: policy.input_dim {spec['policy']['input_dim']} "
                                    f"!= the observation of its run config's env ({obs_dim})")
    except Exception:
        env.close()
        raise
    step = spec.get("source", {}).get("physics_step")
    return ReplayPolicy(env, module.eval(), cfg, export_dir, None if step is None else int(step))
