"""The structured schema of the run config outside env.* and action.*: every top-level field and
the algo, budget, eval and logger groups, with their types (OmegaConf structured configs: an
unknown key, `+`-added ones included, or a value that does not convert to the field's type is
refused) and their ranges (RANGES: every number finite and inside its interval). The env.*
groups have their own dataclasses (parl.config_fields.build_dataclass) and the action group its
interface's constructor (parl.config.interface_kwargs); cross-field rules are in parl.config.

`check_schema(cfg)` raises parl.config_fields.ConfigError naming the key, the value and what is allowed.
"""
from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass, field
from typing import Any, List, Optional

from omegaconf import MISSING, OmegaConf
from omegaconf.errors import ConfigKeyError, OmegaConfBaseException

from parl.config_fields import ConfigError

# numpy seeds its generators with 32-bit unsigned integers.
MAX_SEED = 2**32 - 1


# Types only: the values (and their documentation) live in conf/; MISSING here means "any value of
# this type" (a config of an older parl that lacks a field still validates).
@dataclass
class AlgoSchema:     # conf/algo/sac.yaml
    name: str = MISSING
    cls: Optional[str] = None   # a learner outside parl (parl.agents.learner), registered as name
    loss: str = MISSING
    matmul_precision: str = MISSING
    compile: bool = MISSING
    cudagraphs: bool = MISSING
    hidden_sizes: List[int] = MISSING
    activation: str = MISSING
    critic_layer_norm: bool = MISSING
    success_value: str = MISSING
    batch_size: int = MISSING
    tau: float = MISSING
    lr: float = MISSING
    gamma: float = MISSING
    buffer_size: int = MISSING
    warmup_decisions: int = MISSING
    warmup_fraction: Optional[float] = None
    warmup_scale: float = MISSING
    utd_ratio: float = MISSING
    frames_per_batch: int = MISSING
    alpha_init: float = MISSING
    num_envs: int = MISSING
    collector_backend: str = MISSING


@dataclass
class BudgetSchema:   # conf/config.yaml
    unit: str = MISSING
    amount: int = MISSING


@dataclass
class EvalSchema:     # conf/eval/grid.yaml
    grid_mm: List[float] = MISSING
    trials: int = MISSING
    every: int = MISSING
    at_start: bool = MISSING
    seed: int = MISSING
    save_trajectory_hz: float = MISSING


@dataclass
class LoggerSchema:   # conf/logger/*.yaml
    backend: str = MISSING
    project: str = MISSING
    mode: str = MISSING


@dataclass
class TopSchema:      # conf/config.yaml; env and action are checked by their own classes
    seed: int = MISSING
    budget: BudgetSchema = field(default_factory=BudgetSchema)
    checkpoint_every_s: float = MISSING
    resume: Optional[str] = None
    resume_allow: List[str] = field(default_factory=list)
    run_name: str = MISSING
    progress: bool = MISSING
    torch_threads: int = MISSING
    device: str = MISSING
    env: Any = None
    algo: AlgoSchema = field(default_factory=AlgoSchema)
    action: Any = None
    eval: EvalSchema = field(default_factory=EvalSchema)
    logger: LoggerSchema = field(default_factory=LoggerSchema)
    hydra: Any = None   # present when composed with return_hydra_config; Hydra checks its own schema


@dataclass(frozen=True)
class Range:
    lo: float = -math.inf
    hi: float = math.inf
    lo_open: bool = False
    hi_open: bool = False

    def holds(self, v) -> bool:
        v = float(v)
        return (math.isfinite(v) and (v > self.lo if self.lo_open else v >= self.lo)
                and (v < self.hi if self.hi_open else v <= self.hi))

    def __str__(self) -> str:
        def num(x):
            return "inf" if x == math.inf else "-inf" if x == -math.inf else \
                str(int(x)) if float(x).is_integer() else f"{x:g}"
        lo = "(" if self.lo_open or self.lo == -math.inf else "["
        hi = ")" if self.hi_open or self.hi == math.inf else "]"
        finite = " (finite)" if math.inf in (abs(self.lo), abs(self.hi)) else ""
        return f"{lo}{num(self.lo)}, {num(self.hi)}{hi}{finite}"


POSITIVE = Range(0.0, lo_open=True)
AT_LEAST_1 = Range(1)
NON_NEGATIVE = Range(0.0)
# dotted field -> allowed interval; "[]" applies it to every element of a list field.
RANGES = {
    "seed": Range(0, MAX_SEED),
    "torch_threads": Range(1, 1024),
    "checkpoint_every_s": NON_NEGATIVE,
    "budget.amount": AT_LEAST_1,
    "algo.hidden_sizes[]": Range(1, 1_000_000),
    "algo.batch_size": AT_LEAST_1,
    "algo.tau": Range(0.0, 1.0, lo_open=True),
    "algo.lr": Range(0.0, 1.0, lo_open=True),
    "algo.gamma": Range(0.0, 1.0, hi_open=True),
    "algo.buffer_size": AT_LEAST_1,
    "algo.warmup_decisions": NON_NEGATIVE,
    "algo.warmup_fraction": Range(0.0, 1.0, hi_open=True),
    "algo.warmup_scale": POSITIVE,
    "algo.utd_ratio": POSITIVE,
    "algo.frames_per_batch": AT_LEAST_1,
    "algo.alpha_init": POSITIVE,
    "algo.num_envs": Range(1, 1024),
    "eval.grid_mm[]": Range(-1000.0, 1000.0),
    "eval.trials": AT_LEAST_1,
    "eval.every": AT_LEAST_1,
    "eval.seed": Range(0, MAX_SEED),
    # 1 kHz physics: a trajectory is never saved finer than every physics step
    "eval.save_trajectory_hz": Range(0.0, 1000.0, lo_open=True),
}


def _type_name(hint) -> str:
    return hint.__name__ if isinstance(hint, type) else str(hint).replace("typing.", "")


def _hint(schema, dotted: str):
    """The type annotation of a dotted field of the schema (None if it is not a schema field)."""
    import typing
    cls, hint = schema, None
    for part in re.split(r"\.", re.sub(r"\[\d+\]", "", dotted)):
        if not (isinstance(cls, type) and dataclasses.is_dataclass(cls)):
            return hint
        hints = typing.get_type_hints(cls)
        if part not in hints:
            return None
        hint = cls = hints[part]
    return hint


def _value(cfg, dotted: str):
    try:
        return OmegaConf.select(cfg, re.sub(r"\[(\d+)\]", r".\1", dotted), throw_on_missing=False)
    except Exception:   # noqa: BLE001 - an interpolation that does not resolve
        return "<unresolved>"


def check_types(cfg) -> None:
    """Keys and types of every group but env and action, against TopSchema."""
    try:
        OmegaConf.merge(OmegaConf.structured(TopSchema), cfg)
    except ConfigKeyError as e:
        key = str(getattr(e, "full_key", "") or e.key)
        parent = key.rpartition(".")[0]
        allowed = _allowed_keys(parent)
        raise ConfigError(f"{key}: unknown field{f' of {parent}' if parent else ''}; allowed fields: "
                          f"{', '.join(allowed)}") from None
    except OmegaConfBaseException as e:
        key = str(getattr(e, "full_key", "") or "")
        why = str(e).splitlines()[0]
        hint = _hint(TopSchema, key)
        want = f"expected {_type_name(hint)}" if hint is not None else "invalid value"
        raise ConfigError(f"{key}={_value(cfg, key)!r}: {want} ({why})") from None


def _allowed_keys(parent: str) -> list[str]:
    cls = TopSchema if not parent else _hint(TopSchema, parent)
    return [f.name for f in dataclasses.fields(cls)] if dataclasses.is_dataclass(cls) else []


_ABSENT = object()


def check_ranges(cfg) -> None:
    """Every RANGES field (each element of a "[]" list field) inside its interval."""
    for key, r in RANGES.items():
        if key.endswith("[]"):
            values = list(OmegaConf.select(cfg, key[:-2]) or [])
            items = [(f"{key[:-2]}[{i}]", v) for i, v in enumerate(values)]
        else:
            items = [(key, OmegaConf.select(cfg, key, default=_ABSENT))]
        for k, v in items:
            if v is _ABSENT:       # a field an older config lacks: its default applies (parl.config)
                continue
            if v is None and "Optional" in str(_hint(TopSchema, k)):
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not r.holds(v):
                raise ConfigError(f"{k}={v!r}: allowed range {r}")


# Fields every run reads (a config of any parl version has them, after parl.config.upgrade_config):
# deleting one (`~algo.lr`, `~budget`) is refused here instead of failing where it is read.
REQUIRED = ("seed", "budget.unit", "budget.amount", "run_name", "algo.hidden_sizes", "algo.batch_size", "algo.tau",
            "algo.lr", "algo.gamma", "algo.buffer_size", "algo.warmup_decisions", "algo.utd_ratio",
            "algo.frames_per_batch", "algo.alpha_init", "eval.grid_mm", "eval.trials", "eval.every", "eval.at_start",
            "eval.seed", "logger.backend", "env.task", "env.controller", "env.bounds", "env.obs_scale", "action.name")


def check_required(cfg) -> None:
    """ConfigError naming the first REQUIRED field the config lacks (or holds as null)."""
    for key in REQUIRED:
        parts = key.split(".")
        for i in range(1, len(parts) + 1):   # the outermost part missing: `~budget` names budget
            k = ".".join(parts[:i])
            try:
                v = OmegaConf.select(cfg, k, default=_ABSENT, throw_on_missing=False)
            except Exception:   # noqa: BLE001 - a parent that is not a group (budget=5): check_types says so
                break
            if v is _ABSENT or v is None:
                allowed = RANGES.get(k) or RANGES.get(f"{k}[]")
                raise ConfigError(f"{k}: missing (deleted, or null); the run needs it: give it a value"
                                  + (f" (allowed range {allowed})" if allowed else ""))


def check_schema(cfg) -> None:
    """Types and unknown keys first (so the ranges compare numbers), the required fields, then the ranges."""
    check_types(cfg)
    check_required(cfg)
    check_ranges(cfg)
