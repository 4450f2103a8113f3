"""A composed config validated, once, into the typed RunConfig the run reads: every group by its
dataclass (parl.config_fields.build_dataclass), the env's parts (parl.config.parts), then the
rules across fields (budget, evaluation period, batch, device, memory, paths)."""
from __future__ import annotations

import json
import os
from dataclasses import dataclass
from typing import Any

from omegaconf import DictConfig, OmegaConf

from parl.agents.learner import algo_config
from parl.config.learner_budget import check_budget
from parl.config.memory import check_memory
from parl.config.parts import env_parts, task_type
from parl.config_fields import ConfigError, build_dataclass
from parl.config_schema import TopConfig, parl_defaults, top_fields
from parl.evaluation.config import EvalConfig
from parl.evaluation.registry import use as use_metrics
from parl.evaluation.schedule import EvalSchedule
from parl.training.loggers import LoggerConfig


@dataclass(frozen=True)
class RunConfig:
    """A run config validated into its typed parts (run_config): what the training loop reads."""
    top: TopConfig          # seed, budget, checkpointing, run name, progress, threads, device
    algo: Any               # the learner's config dataclass (SACConfig, or an outside learner's own)
    eval: EvalConfig
    logger: LoggerConfig
    env: dict               # parl.envs.factory.make_env's keyword arguments (typed task, gains, bounds, scales)
    tree: dict              # the whole config as plain data, resolved: what run dirs and checkpoints store

    @property
    def budget(self):
        return self.top.budget

    @property
    def schedule(self) -> EvalSchedule:
        """When this run evaluates, how often, at what cost (parl.evaluation.schedule)."""
        e = self.eval
        return EvalSchedule.of(self.top.budget.amount, e.every, e.at_start, e.grid_mm, e.trials, self.env["task"].timeout)


def typed(cfg) -> RunConfig:
    """`cfg` as its RunConfig: itself when it is one (validated at the entry point), else run_config(cfg)."""
    return cfg if isinstance(cfg, RunConfig) else run_config(cfg)


def run_config(cfg) -> RunConfig:
    """Every check that can be made before a run starts, once, into the typed parts the run reads:
    each group by its dataclass (keys, types, ranges, choices: parl.config_fields.build_dataclass;
    the learner's and the task's own classes, the interface's constructor), then the rules across
    fields. ConfigError naming the field otherwise."""
    if not hasattr(cfg, "items"):
        raise ConfigError(f"config={cfg!r}: expected a group of fields")
    top = build_dataclass("", TopConfig, top_fields(cfg))
    _check_names(cfg)
    try:
        a = algo_config(cfg.get("algo", None) or {})
    except ConfigError:
        raise
    except ValueError as e:
        raise ConfigError(str(e)) from None
    e = build_dataclass("eval", EvalConfig, cfg.get("eval", None) or {})
    try:
        use_metrics(e.metrics)   # imported and registered now: a bad entry fails before anything is written
    except ValueError as err:
        raise ConfigError(str(err)) from None
    logger = build_dataclass("logger", LoggerConfig, cfg.get("logger", None) or {})
    if cfg.get("env", None) is None or cfg.get("action", None) is None:
        raise ConfigError(f"{'env' if cfg.get('env', None) is None else 'action'}: missing (deleted, or null); "
                          "the run needs it")
    env, iface = env_parts(cfg)
    device = top.device
    if a.cudagraphs and device == "cpu":
        raise ConfigError("algo.cudagraphs=true needs device=cuda (or auto on a machine with a GPU), got device='cpu'")
    if device == "cuda" or a.cudagraphs:
        import torch   # only here: validating a CPU config imports no torch (a refusal in ~1 s)
        if not torch.cuda.is_available():
            raise ConfigError(f"device={device!r}, algo.cudagraphs={a.cudagraphs}: "
                              "needs a CUDA device and torch sees none (use device=auto or cpu)")
    check_memory(a, iface)
    check_budget(top, a, iface)
    one_decision = 1 if top.budget.unit == "decisions" else int(iface.decision_steps)
    if e.every < one_decision:
        raise ConfigError(f"eval.every={e.every}: must be >= one {iface.name} decision in budget.unit={top.budget.unit} "
                          f"({one_decision})")
    # The loop stops and evaluates at batch boundaries only: a batch longer than the budget or the
    # evaluation period runs past the plan (frames_per_batch=16 on APF's smoke budget of 4,000
    # physics steps ran 32,000 and evaluated once of the 2 planned).
    batch = int(a.frames_per_batch) * one_decision
    unit = "decisions" if top.budget.unit == "decisions" else "physics steps"
    field, amount = min((("budget.amount", int(top.budget.amount)), ("eval.every", int(e.every))), key=lambda f: f[1])
    if batch > amount:
        raise ConfigError(f"algo.frames_per_batch={a.frames_per_batch}: one batch of {a.frames_per_batch} {iface.name} "
                          f"decisions is up to {batch} {unit}, more than {field}={amount} (the run stops and evaluates "
                          f"at batch boundaries only); allowed range [1, {max(1, amount // one_decision)}]")
    try:
        task_type(cfg).check_eval_grid(env["task"], list(e.grid_mm))
    except ValueError as err:
        raise ConfigError(str(err)) from None
    return RunConfig(top=top, algo=a, eval=e, logger=logger, env=env, tree=run_tree(cfg))


def run_tree(cfg) -> dict:
    """The whole config as plain data, resolved, without Hydra's own node (return_hydra_config),
    which is no part of the run's config."""
    if isinstance(cfg, DictConfig):
        return OmegaConf.to_container(OmegaConf.masked_copy(cfg, [k for k in cfg if k != "hydra"]), resolve=True)
    return {k: v for k, v in dict(cfg).items() if k != "hydra"}


_ABSENT = object()


def check_complete(cfg) -> None:
    """ConfigError naming the first declared field a composed config lacks: one deleted on the
    command line (`~algo.lr`, `~budget`) is refused rather than run with its default unseen
    (a stored config of an older parl lacks fields on purpose: run_config fills them)."""
    def walk(node, prefix):
        for k, v in node.items():
            if k == "cls":
                continue
            key = f"{prefix}{k}"
            if OmegaConf.select(cfg, key, default=_ABSENT, throw_on_missing=False) is _ABSENT:
                raise ConfigError(f"{key}: missing (deleted); the run needs it: give it a value (parl-train --help "
                                  "lists each field's default)")
            if isinstance(v, dict):
                walk(v, key + ".")
    walk(parl_defaults(), "")


def validate(cfg) -> RunConfig:
    """A composed config's checks: every declared field present (check_complete), then run_config."""
    check_complete(cfg)
    return run_config(cfg)


# Composed trees validated in this process (validated()), by their canonical JSON.
_VALIDATED: dict[str, RunConfig] = {}


def _tree_key(cfg) -> str:
    return json.dumps(run_tree(cfg), sort_keys=True, default=repr)


def validated(cfg) -> RunConfig:
    """validate(cfg), once per composed tree in this process: the entry point checks every job of
    a command line before Hydra starts (check_command_line), and a job Hydra then runs here gets
    that RunConfig back instead of validating its own, equal, tree again. (A job a launcher runs
    in another process validates there, once.)"""
    key = _tree_key(cfg)
    rc = _VALIDATED.get(key)
    if rc is None:
        rc = _VALIDATED[key] = validate(cfg)
    return rc


def _leaves_dir(name: str) -> bool:
    """True when joining `name` to a directory would name a path outside it (absolute, or `..`
    above it after normalization)."""
    norm = os.path.normpath(str(name))
    return os.path.isabs(norm) or norm == ".." or norm.startswith(".." + os.sep)


def _check_names(cfg) -> None:
    """Config values that become paths stay inside the run dir: run_name is a logger's directory
    under it (<run>/logs/<run_name>, <run>/tensorboard/<run_name>). resume_allow names fields of
    the config (a misspelt one would let nothing through while looking as if it did)."""
    name = cfg.get("run_name", None)
    if name is not None and ("\x00" in str(name) or _leaves_dir(str(name))):
        raise ConfigError(f"run_name={str(name)!r}: names a path outside the run dir (it becomes the loggers' "
                          "directory under it); allowed: a name, or a relative path that stays below the run dir")
    for field in cfg.get("resume_allow", None) or []:
        if OmegaConf.select(cfg, str(field), default=_NO_FIELD) is _NO_FIELD:
            raise ConfigError(f"resume_allow=[{', '.join(map(str, cfg.resume_allow))}]: {str(field)!r} is no field of "
                              "the config; allowed: dotted fields or groups the config has (algo, algo.lr, eval.every, ...)")


_NO_FIELD = object()
