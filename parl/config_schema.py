"""The run config's top level and its budget, and where Hydra's defaults come from.

Each group's fields are declared once, in one dataclass with each field's default, type, range or
choices and doc (parl.config_fields.setting): the top level and `budget` here, `eval` in
parl.evaluation.config, `logger` in parl.training.loggers, `algo` by the learner it names
(parl.agents.registry.register(name, config=...); SAC's: parl.agents.sac_config), `env.controller`,
`env.bounds` and `env.obs_scale` in parl.sim.impedance, parl.control.reference and parl.tasks.base,
`env.task` by the task's config class, `action` by the interface's config_cls. `store_defaults()`
puts those defaults in Hydra's ConfigStore (`parl_defaults`, first in conf/config.yaml's defaults
list; `declared/task/<name>` and `declared/action/<name>` for each task and interface parl ships,
first in its conf/task/<name>.yaml or conf/action/<name>.yaml: a group of their own, so they are
no options of `task=` or `action=`), so the YAML files hold presets and
overrides only (tests/test_config_defaults_once.py fails on a YAML value that repeats a default).
The defaults are stored as plain dicts, not typed nodes: a learner or task from outside parl may
add fields of its own, which its own dataclass then checks (parl.config.run_config).
"""
from __future__ import annotations

import copy
import functools
import textwrap
from dataclasses import dataclass, field
from typing import Any, List, Optional

from hydra.core.config_store import ConfigStore

from parl.agents.sac_config import SACConfig
from parl.config_fields import AT_LEAST_1, NON_NEGATIVE, SEED, Range, defaults_of, docs_of, flat, legacy_of, setting
from parl.control.reference import ReferenceBounds
from parl.evaluation.config import EvalConfig
from parl.sim.impedance import ImpedanceGains
from parl.tasks.base import ObsScale
from parl.tasks.registry import BUILTIN, builtin_config_class
from parl.training.loggers import LoggerConfig

BUDGET_UNITS = ("decisions", "physics_steps")
DEVICES = ("cpu", "cuda", "auto")


@dataclass
class BudgetConfig:
    """Training budget (docs/design.md "Budget unit", reading R1)."""
    unit: str = setting("decisions", "decisions (policy decisions = the paper text's environment steps) | "
                        "physics_steps (1 kHz simulation steps: equal simulated time for every method)",
                        choices=BUDGET_UNITS)
    amount: int = setting(5_000_000, "in budget.unit; the run stops at the first batch boundary at or past it "
                          "(paper: 5x10^6 environment steps; experiment=quick, the default preset, sets its own)",
                          AT_LEAST_1)


# Which checkpoint a continued run reads (parl.training.checkpoint.load_resume_checkpoint).
RESUME_CHECKPOINTS = ("last", "previous")


@dataclass
class TopConfig:
    """The fields at the top of the run config; the groups have their own classes (module doc)."""
    seed: int = setting(0, "one seed for torch, numpy, the simulator noise and replay sampling", SEED)
    budget: BudgetConfig = field(default_factory=BudgetConfig)
    checkpoint_every_s: float = setting(600, "also checkpoint when this many wall-clock seconds passed since the "
                                        "last one (a kill loses at most that much work); 0: only at evaluations",
                                        NON_NEGATIVE, legacy=0)
    resume: Optional[str] = setting(None, "a run dir to continue (checkpoint + CSVs) with the config stored in its "
                                    "checkpoint; null starts fresh (a run dir holding a checkpoint of the same "
                                    "config continues)")
    resume_allow: List[str] = setting([], "fields (or groups: algo) a continued run may take from the command line "
                                      "although its checkpoint stored another value; each change is logged to "
                                      "<run dir>/config_changes.jsonl")
    resume_checkpoint: str = setting("last", "which checkpoint a continued run reads: last (checkpoint.pt; one that "
                                     "does not read stops the run with the reason) | previous (checkpoint.prev.pt, "
                                     "the one checkpoint.pt replaced: only when asked for)",
                                     choices=RESUME_CHECKPOINTS)
    run_name: str = setting("${action.name}_s${seed}", "name of the run in the loggers")
    progress: bool = setting(True, "tqdm progress bar on stderr")
    torch_threads: int = setting(1, "torch intra-op threads per run (1: two runs share 2 cores well)",
                                 Range(1, 1024))
    device: str = setting("cpu", "learner device (networks, replay storage, SAC update): cpu | cuda | auto (cuda if "
                          "visible); collection and evaluation stay on the CPU", choices=DEVICES)
    # the groups: each checked by its own class (parl.config.run_config)
    env: Any = None
    algo: Any = None
    action: Any = None
    eval: Any = None
    logger: Any = None
    hydra: Any = None   # present when composed with return_hydra_config; Hydra checks its own schema


GROUPS = ("env", "algo", "action", "eval", "logger", "hydra")


def top_fields(cfg) -> dict:
    """The top level of a config without its groups: what TopConfig checks."""
    return {k: v for k, v in cfg.items() if k not in GROUPS}


def parl_defaults() -> dict:
    """Every default parl declares outside the action and task groups, as one tree."""
    top = {k: v for k, v in defaults_of(TopConfig).items() if k not in GROUPS}
    # algo.cls, like env.task's name and cls, chooses code rather than configuring it: a learner
    # file sets it where it needs it (an unset one stays out of the stored config, as before)
    algo = {k: v for k, v in defaults_of(SACConfig).items() if k != "cls"}
    return {**top, "algo": algo, "eval": defaults_of(EvalConfig), "logger": defaults_of(LoggerConfig),
            "env": {"controller": defaults_of(ImpedanceGains), "bounds": defaults_of(ReferenceBounds),
                    "obs_scale": defaults_of(ObsScale)}}


def action_defaults() -> dict[str, dict]:
    """name -> the `action` defaults of each interface parl ships: its config_cls's (the
    interface's single source of them; null-defaulted ones are computed by the interface or are
    a legacy field, and stay out of the composed config), its name and its reference bounds (the
    class's)."""
    from parl.interfaces.base import shipped_interfaces   # deferred: numba (parl.control); import parl.main stays light
    out = {}
    for name, cls in shipped_interfaces().items():
        values = {k: v for k, v in defaults_of(cls.config_cls).items() if v is not None}
        out[name] = {"name": name, **values, "reference_bounds": list(cls.reference_bounds)}
    return out


def shipped_interface_configs() -> dict[str, type]:
    """name -> config_cls of each interface parl ships (for --help)."""
    from parl.interfaces.base import shipped_interfaces   # deferred: as action_defaults
    return {n: c.config_cls for n, c in shipped_interfaces().items()}


def task_defaults() -> dict[str, dict]:
    """name -> the defaults of each task parl ships (its config class)."""
    return {name: defaults_of(builtin_config_class(name)) for name in BUILTIN}


def fields_help(width: int = 110) -> str:
    """One line per documented field (`group.field=default  doc`), from the same dataclasses that
    declare them: the fields section of `parl-train --help` ($ doubled: the help is a string.Template)."""

    def shown(v) -> str:
        return "null" if v is None else str(v).lower() if isinstance(v, bool) else \
            "[" + ",".join(map(str, v)) + "]" if isinstance(v, (list, tuple)) else str(v)

    lines = []
    for title, prefix, cls in (("run", "", TopConfig), ("algo (SAC; a learner of its own declares its own)", "algo.",
                                                         SACConfig),
                               ("eval", "eval.", EvalConfig), ("logger", "logger.", LoggerConfig),
                               ("env.task (peg_in_hole, the default task; each task declares its own)", "env.task.",
                                builtin_config_class("peg_in_hole")),
                               ("env.controller", "env.controller.", ImpedanceGains),
                               ("env.bounds", "env.bounds.", ReferenceBounds), ("env.obs_scale", "env.obs_scale.", ObsScale),
                               *((f"action={name} (beside action.reference_bounds and action.obs_exclude)", "action.",
                                  cls) for name, cls in shipped_interface_configs().items())):
        lines.append(f"  {title}:")
        for key, default, doc in docs_of(cls, prefix):
            head = f"    {key}={shown(default)}"
            pad = head.ljust(36) if len(head) < 36 else head + "  "
            body = textwrap.wrap(doc, max(40, width - len(pad)))
            lines.append(pad + body[0])
            lines += [" " * len(pad) + b for b in body[1:]]
    return "\n".join(lines).replace("$", "$$")   # Hydra fills the help template with string.Template


def implied_values(tree: dict) -> dict[str, object]:
    """{dotted field: value} of every declared field of the groups above and of the task `tree`
    names (env.task.name, default peg_in_hole): what a config that lacks the field runs with (its
    legacy value where its setting declares one, else its default). A stored config of an older
    parl is compared with today's through it (parl.training.resume)."""

    base, actions, tasks, legacy = _declared()
    values = dict(base)
    action = (tree.get("action") or {}).get("name")
    values.update(actions.get(action, {}))
    task = ((tree.get("env") or {}).get("task") or {}).get("name") or "peg_in_hole"
    values.update(tasks.get(task, {}))
    values.update(legacy)
    # a config from before env.obs_scale.velocity divided tcp_vel by its env.bounds.v_max: that value
    v_max = ((tree.get("env") or {}).get("bounds") or {}).get("v_max")
    values["env.obs_scale.velocity"] = values["env.bounds.v_max"] if v_max is None else v_max
    return copy.deepcopy(values)   # the caller's own: the cached declarations stay as declared


@functools.lru_cache(maxsize=1)
def _declared() -> tuple[dict, dict, dict, dict]:
    """The flat declarations implied_values reads, built once per process: parl's defaults, each
    shipped interface's and task's, and the legacy values of the top level and groups."""
    legacy = {}
    for prefix, cls in (("", TopConfig), ("algo.", SACConfig), ("eval.", EvalConfig), ("logger.", LoggerConfig)):
        legacy.update({f"{prefix}{k}": v for k, v in legacy_of(cls).items()})
    return (flat(parl_defaults()), {n: flat(d, "action.") for n, d in action_defaults().items()},
            {n: flat(d, "env.task.") for n, d in task_defaults().items()}, legacy)


_STORED = False


def store_defaults() -> None:
    """Put parl's defaults in Hydra's ConfigStore (once per process; before any composition)."""
    global _STORED
    if _STORED:
        return
    cs = ConfigStore.instance()
    cs.store(name="parl_defaults", node=parl_defaults())
    for name, values in task_defaults().items():
        cs.store(group="declared/task", name=name, node=values)
    for name, values in action_defaults().items():
        cs.store(group="declared/action", name=name, node=values)
    _STORED = True
