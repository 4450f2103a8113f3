"""From a composed Hydra config to the objects parl builds, with every field validated up front.

Validation errors are `ConfigError`s naming the field, the value and what is allowed; the entry
point turns them into one message and exit code 2 before anything is written under outputs/.
The env.* groups' keys and types are checked by OmegaConf, against structured configs of their
dataclasses (parl.config_fields.build_dataclass); the ranges by the dataclasses' validate() and the checks below.
"""
from __future__ import annotations

import difflib
import inspect
import itertools
import json
import math
import os
import re
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hydra import compose as hydra_compose
from hydra import initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hydra.core.override_parser.overrides_parser import OverridesParser
from omegaconf import DictConfig, OmegaConf, open_dict

from parl.agents.learner import algo_config, learner_choice
from parl.code_trust import trust_config
from parl.config_fields import ConfigError, build_dataclass
from parl.config_schema import TopConfig, parl_defaults, store_defaults, top_fields
from parl.control.reference import ReferenceBounds
from parl.evaluation.config import EvalConfig
from parl.evaluation.registry import use as use_metrics
from parl.evaluation.schedule import EvalSchedule
from parl.interfaces import get_interface, interface_class
from parl.interfaces.base import GENERIC_ACTION_FIELDS, check_known_fields
from parl.paths import CONF_DIR
from parl.sim.impedance import ImpedanceGains
from parl.tasks.base import ObsScale
from parl.tasks.registry import task_class
from parl.training.loggers import LoggerConfig


def _plain(node) -> dict[str, Any]:
    return OmegaConf.to_container(node, resolve=True) if isinstance(node, DictConfig) else dict(node)


# env.task fields that choose the task rather than configure it (conf/task/<name>.yaml)
TASK_SELECTORS = ("name", "cls")


def task_type(cfg):
    """The Task class of env.task: `name` (default peg_in_hole) among the registered tasks, or
    `cls` ("package.module.Class") imported and registered under that name; ConfigError naming
    the field otherwise."""
    t = cfg.env.task
    try:
        return task_class(t.get("name", None), t.get("cls", None))
    except ValueError as e:
        raise ConfigError(str(e)) from None


def task_config(cfg):
    """The task's config dataclass (its config_cls) built from env.task, validated."""
    values = {k: v for k, v in _plain(cfg.env.task).items() if k not in TASK_SELECTORS}
    return build_dataclass("env.task", task_type(cfg).config_cls, values)


def controller_gains(cfg) -> ImpedanceGains:
    return build_dataclass("env.controller", ImpedanceGains, _plain(cfg.env.controller))


def reference_bounds(cfg) -> ReferenceBounds:
    """env.bounds: v_max, l_max (> 0, finite) and integration (tick | update); ReferenceBounds.validate
    names the field. Which bounds apply is per interface (action.reference_bounds, get_interface)."""
    return build_dataclass("env.bounds", ReferenceBounds, _plain(cfg.env.bounds))


def obs_scale(cfg) -> ObsScale:
    """env.obs_scale: every divisor positive and finite (its settings' ranges)."""
    return build_dataclass("env.obs_scale", ObsScale, _plain(cfg.env.obs_scale))


def interface_kwargs(cfg) -> tuple[str, dict]:
    """(action.name, the other action fields): get_interface's arguments. `action.cls`, when set,
    is imported here, so a bad path fails before anything runs; it stays in the keyword arguments
    so that every process building the env (collector workers, export, the robot runtime via
    policy.json) imports the same class."""
    a = _plain(cfg.action)
    name = a.pop("name", None)
    try:
        cls = interface_class(name, a.get("cls"))
    except ValueError as e:
        raise ConfigError(str(e)) from None
    check_action_fields(name, cls, a)
    return name, a




def check_action_fields(name: str, cls, fields: dict) -> None:
    """Each action field is one of the interface's: a field of its config_cls (keys, types,
    ranges and choices: build_dataclass), or for an interface without one a parameter of its
    constructor, of the type it annotates (int, float: finite, bool; optional ones may be null;
    ranges are then its own checks). ConfigError naming action.<field> otherwise."""
    if cls.config_cls is not None:
        try:
            check_known_fields(name, cls.config_cls, fields)
        except ValueError as e:
            raise ConfigError(str(e)) from None
        build_dataclass("action", cls.config_cls, {k: v for k, v in fields.items() if k not in GENERIC_ACTION_FIELDS})
        return
    sig = inspect.signature(cls.__init__)
    params = [k for k, p in sig.parameters.items() if k != "self" and p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)]
    open_kw = any(p.kind == p.VAR_KEYWORD for p in sig.parameters.values())
    try:
        hints = typing.get_type_hints(cls.__init__)
    except Exception:   # noqa: BLE001 - an annotation that does not resolve: no type check
        hints = {}
    for k, v in fields.items():
        if k in GENERIC_ACTION_FIELDS:
            continue
        if k not in params:
            if open_kw:
                continue
            raise ConfigError(f"action.{k}: unknown field of action.name={name}; allowed fields: "
                              f"{', '.join(list(GENERIC_ACTION_FIELDS) + params)}")
        hint = hints.get(k)
        args = typing.get_args(hint)
        optional = type(None) in args
        base = next((t for t in args if t is not type(None)), None) if args else hint
        if v is None and optional:
            continue
        ok = {int: isinstance(v, int) and not isinstance(v, bool),
              float: isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v),
              bool: isinstance(v, bool)}.get(base, True)
        if not ok:
            want = f"{base.__name__}{' (finite)' if base is float else ''}{' or null' if optional else ''}"
            raise ConfigError(f"action.{k}={v!r}: expected {want} (action.name={name})")


# the env group's parts (conf/env/*.yaml and conf/task/*.yaml): each is checked by its dataclass
ENV_PARTS = ("task", "controller", "bounds", "obs_scale")


def _env_parts(cfg):
    """make_env's keyword arguments, validated, and the interface they build (built once)."""
    extra = [k for k in cfg.env if k not in ENV_PARTS]
    if extra:   # `+env.foo=1`: no part reads it, so it would be stored and ignored
        raise ConfigError(f"env.{extra[0]}: unknown field of env; allowed fields: {', '.join(ENV_PARTS)}")
    name, kw = interface_kwargs(cfg)
    out = dict(action=name, action_kwargs=kw, task=task_config(cfg), gains=controller_gains(cfg),
               bounds=reference_bounds(cfg), obs_scale=obs_scale(cfg))
    try:
        iface = get_interface(name, **kw)
    except (TypeError, ValueError) as e:
        raise ConfigError(str(e)) from None
    ref_steps = getattr(iface, "ref_every", None)
    if ref_steps is not None and ref_steps > iface.decision_steps:
        # the field would be re-evaluated less often than a decision changes it: never, in effect
        raise ConfigError(f"action.reference_period={kw.get('reference_period')}: longer than one decision "
                          f"(action.decision_period={kw.get('decision_period')}); allowed range: "
                          f"(0, {kw.get('decision_period')}] s")
    _check_stiffness(out["gains"])
    return out, iface


# Translational stiffness of the impedance controller, N/m. The 1 kHz simulation of the tip
# diverges when sqrt(K / m_eff) dt nears 2 (K ~ 1e7 for 3 kg): a tcp_vel episode ran clean at
# 1e6 and ended in a simulation fault at 1e7 (and at 1e12 every episode did, while the run said
# "done"). 1e6 is also ~300x the stiffest Cartesian setting a Franka arm is run at.
STIFFNESS_MAX = 1.0e6


def _check_stiffness(gains) -> None:
    k = max(float(v) for v in gains.stiffness)
    if k > STIFFNESS_MAX:
        raise ConfigError(f"env.controller.stiffness={list(gains.stiffness)}: allowed range (0, {STIFFNESS_MAX:g}] N/m "
                          "per axis (stiffer than that, the 1 kHz simulation diverges)")


def env_kwargs(cfg) -> dict:
    """Keyword arguments of parl.envs.factory.make_env, validated."""
    return _env_parts(cfg)[0]


def compose(overrides=(), check: bool = True) -> DictConfig:
    """The config `python -m parl.main <overrides>` runs (conf/, Hydra's compose API), validated
    unless check=False."""

    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
            cfg = hydra_compose(config_name="config", overrides=list(overrides))
    finally:
        GlobalHydra.instance().clear()
    trust_config(cfg)   # the caller's own overrides: the code they name is trusted (parl.code_trust)
    if check:
        validate(cfg)
    return cfg


# Hydra flags after which `python -m parl.main` runs no training (help, printing the config, ...).
NO_RUN_FLAGS = ("-h", "--help", "--hydra-help", "-i", "--info", "-c", "--cfg", "-p", "--package", "--resolve",
                 "-sc", "--shell-completion", "--version", "-cp", "--config-path", "-cn", "--config-name",
                 "-cd", "--config-dir")
# Hydra flags that unpickle a file: --experimental-rerun loads <run dir>/.hydra/config.pickle, so
# a planted file runs code, and the run it starts skips parl's checks.
PICKLE_FLAGS = ("--experimental-rerun",)


def refused_flag(args) -> str | None:
    """One line when the command line names a flag that loads a pickle (PICKLE_FLAGS, or any
    prefix argparse would expand to one: `--exp`), None otherwise."""
    for a in args:
        if a == "--":
            break
        flag = a.split("=", 1)[0]
        if len(flag) > 2 and flag.startswith("--") and any(f.startswith(flag) for f in PICKLE_FLAGS):
            return (f"{flag}: Hydra's rerun unpickles a run dir's .hydra/config.pickle, and a pickle can run any "
                    "code: continue a run with resume=<run dir>, or rerun its command line (<run dir>/.hydra/"
                    "overrides.yaml)")
    return None


def check_command_line(args) -> str | None:
    """The first ConfigError message of the runs `python -m parl.main <args>` would start, None
    when every one validates: checked before Hydra creates a run or sweep dir, so a bad value
    leaves nothing behind. Each job of a multirun (-m; the basic sweeper's expansion of `a=1,2`)
    is checked. Not checked here (None): `resume=` (its config is the checkpoint's, checked when
    read), help and config-printing flags, and command lines Hydra itself refuses (Hydra says why)."""


    args = list(args)
    if any(a.split("=")[0] in NO_RUN_FLAGS for a in args):
        return None
    multirun = "-m" in args or "--multirun" in args
    # hydra.* overrides are Hydra's, except the search path: a config group outside conf/ (an
    # external learner, task or interface) composes only with it
    overrides = [a for a in args if not a.startswith("-") and (not a.lstrip("+~").startswith("hydra")
                                                              or a.lstrip("+").startswith("hydra.searchpath="))]
    try:
        parsed = OverridesParser.create().parse_overrides(overrides)
        if any(o.key_or_group == "resume" and o.value() is not None for o in parsed):
            return None
        choices = []
        for o in parsed:
            key = o.get_key_element()
            if o.key_or_group == "hydra.searchpath":   # Hydra's own key: passed through as written
                choices.append([next(a for a in overrides if a.lstrip("+").startswith("hydra.searchpath="))])
                continue
            if o.is_sweep_override():
                if not (multirun and o.is_discrete_sweep()):
                    return None
                choices.append([f"{key}={v}" for v in o.sweep_string_iterator()])
            else:
                choices.append([f"{key}={o.get_value_element_as_str()}"])
    except Exception:   # noqa: BLE001 - Hydra reports a command line it cannot parse itself
        return None
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
            for job in itertools.product(*choices):
                try:
                    cfg = hydra_compose(config_name="config", overrides=list(job))
                except Exception as e:   # noqa: BLE001 - a typo gets one line; anything else Hydra's own message
                    return hydra_typo(str(e))
                trust_config(cfg)   # composed from the user's own command line and config dirs
                try:
                    validated(cfg)
                except ConfigError as e:
                    return f"{e}" + (f" (job {','.join(job)})" if multirun and len(choices) else "")
    finally:
        GlobalHydra.instance().clear()
    return None


def _config_keys() -> list[str]:
    """Every dotted key of the default config (and its groups' names), for suggestions; inside
    check_command_line's Hydra context."""

    cfg = hydra_compose(config_name="config")
    keys: list[str] = []

    def walk(node, prefix):
        for k, v in node.items():
            key = f"{prefix}{k}"
            keys.append(key)
            if OmegaConf.is_dict(v):
                walk(v, key + ".")

    walk(cfg, "")
    return list(dict.fromkeys(keys + sorted(d.name for d in Path(CONF_DIR).iterdir() if d.is_dir())))


def hydra_typo(message: str) -> str | None:
    """One line, with the closest names, for Hydra's message about an unknown key or group option
    (`acton=apf`, `action=apff`, `algo.lrr=1`); None for any other message (Hydra reports it)."""

    key = re.search(r"Could not override '([^']+)'", message) or re.search(r"Key '([^']+)' is not in struct", message)
    option = re.search(r"Could not find '([^']+)/([^'/]+)'", message)
    if option:
        group, name = option.groups()
        folder = Path(CONF_DIR) / group
        allowed = sorted(f.stem for f in folder.glob("*.yaml")) if folder.is_dir() else []
        near = difflib.get_close_matches(name, allowed, n=2)
        return (f"{group}={name}: no such option of {group}" + (f"; did you mean {' or '.join(near)}?" if near else "")
                + (f" (allowed: {', '.join(allowed)})" if allowed else ""))
    if key:
        name = key.group(1)
        near = difflib.get_close_matches(name, _config_keys(), n=2, cutoff=0.6)
        return (f"{name}: no such field or group" + (f"; did you mean {' or '.join(near)}?" if near else "")
                + " (a new field needs +: +" + name + "=...; parl-train --help lists the fields)")
    return None


def upgrade_config(cfg: DictConfig) -> DictConfig:
    """An older config in today's fields: budget.unit=physics_steps, same amounts, for one written
    before budget.unit existed (top-level budget_physics_steps and eval.every_physics_steps); the
    learner as algo.name (and algo.cls) for one that named it by algo._target_ or not at all
    (parl.agents.learner.learner_choice)."""
    if "algo" in cfg:
        with open_dict(cfg):
            if "_target_" in cfg.algo or cfg.algo.get("name", None) is None:
                choice = learner_choice(cfg.algo)
                cfg.algo.pop("_target_", None)
                cfg.algo.update(choice)
    if "budget_physics_steps" in cfg and "budget" not in cfg:
        with open_dict(cfg):
            cfg.budget = {"unit": "physics_steps", "amount": int(cfg.budget_physics_steps)}
            del cfg["budget_physics_steps"]
            if "every_physics_steps" in cfg.eval:
                cfg.eval.every = int(cfg.eval.every_physics_steps)
                del cfg.eval["every_physics_steps"]
            cfg.setdefault("checkpoint_every_s", 0)
    return cfg


def warmup_decisions(algo, budget_decisions: int | None = None) -> int:
    """Random-action decisions before learning. With algo.warmup_fraction set: that fraction of the
    run's decisions (`budget_decisions`, see min_decisions), never below one batch (algo.batch_size);
    otherwise the tuned warm-up times algo.warmup_scale."""
    algo = algo_config(algo)
    frac = algo.warmup_fraction
    if frac is not None:
        if budget_decisions is None:
            raise ValueError("algo.warmup_fraction is set: the warm-up needs the run's budget in decisions")
        return max(int(algo.batch_size), int(round(float(frac) * int(budget_decisions))))
    return int(round(float(algo.warmup_decisions) * float(algo.warmup_scale)))


def updates_per_batch(algo) -> int:
    """Gradient steps after each collected batch: algo.frames_per_batch x algo.utd_ratio, rounded."""
    algo = algo_config(algo)
    return int(round(int(algo.frames_per_batch) * float(algo.utd_ratio)))


def min_decisions(cfg, decision_steps: int) -> int:
    """The fewest policy decisions a run of this budget makes. In physics steps a decision lasts
    at most `decision_steps` (an episode can end inside one), so a budget B gives >= ceil(B / d)."""
    amount = int(cfg.budget.amount)
    return amount if cfg.budget.unit == "decisions" else -(-amount // int(decision_steps))


def _warmup_rule(a) -> str:
    if a.warmup_fraction is not None:
        return f"algo.warmup_fraction={a.warmup_fraction} of the run, >= algo.batch_size={a.batch_size}"
    return f"algo.warmup_decisions={a.warmup_decisions} x algo.warmup_scale={a.warmup_scale}"


def _validate_budget(cfg, a, iface) -> None:
    b = cfg.budget
    if updates_per_batch(a) < 1:
        raise ConfigError(f"algo.utd_ratio={a.utd_ratio} x algo.frames_per_batch={a.frames_per_batch} rounds to "
                          f"{updates_per_batch(a)} gradient steps per batch: no update would ever be made "
                          f"(need utd_ratio > {0.5 / int(a.frames_per_batch):g})")
    n = min_decisions(cfg, iface.decision_steps)
    warm = warmup_decisions(a, n)
    what = (f"budget.amount={b.amount} decisions" if b.unit == "decisions" else
            f"budget.amount={b.amount} physics steps (>= {n} {iface.name} decisions of "
            f"{iface.decision_steps} physics steps)")
    if n - warm < int(a.batch_size):
        raise ConfigError(f"{what} leaves {n - warm} decisions after the warm-up of {warm} decisions "
                          f"({_warmup_rule(a)}), "
                          f"fewer than one batch (algo.batch_size={a.batch_size}): the run would learn "
                          f"from less than one batch; raise the budget or lower the warm-up or batch size")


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
    env, iface = _env_parts(cfg)
    device = top.device
    if a.cudagraphs and device == "cpu":
        raise ConfigError("algo.cudagraphs=true needs device=cuda (or auto on a machine with a GPU), got device='cpu'")
    if device == "cuda" or a.cudagraphs:
        import torch   # only here: validating a CPU config imports no torch (a refusal in ~1 s)
        if not torch.cuda.is_available():
            raise ConfigError(f"device={device!r}, algo.cudagraphs={a.cudagraphs}: "
                              "needs a CUDA device and torch sees none (use device=auto or cpu)")
    _check_memory(a, iface)
    _validate_budget(top, a, iface)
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
    if isinstance(cfg, DictConfig):   # Hydra's own node (return_hydra_config) is no part of the run's config
        tree = OmegaConf.to_container(OmegaConf.masked_copy(cfg, [k for k in cfg if k != "hydra"]), resolve=True)
    else:
        tree = {k: v for k, v in dict(cfg).items() if k != "hydra"}
    return RunConfig(top=top, algo=a, eval=e, logger=logger, env=env, tree=tree)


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
    tree = OmegaConf.to_container(OmegaConf.masked_copy(cfg, [k for k in cfg if k != "hydra"]), resolve=True) \
        if isinstance(cfg, DictConfig) else {k: v for k, v in dict(cfg).items() if k != "hydra"}
    return json.dumps(tree, sort_keys=True, default=repr)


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
# What the learner keeps in memory, in float32 values per network parameter: the actor's weights,
# gradients and two Adam moments (4), the twin critics' (4 each) and their targets (1 each).
ACTOR_COPIES, CRITIC_COPIES = 4, 10
# Per-sample values of one update's activations (forward and backward through actor and critics).
ACTIVATION_COPIES = 6
# The observation size used for the bound: more than any interface's (VICES: 27).
OBS_DIM_BOUND = 64


def _mlp_params(sizes) -> int:
    return sum((a + 1) * b for a, b in zip(sizes[:-1], sizes[1:]))


def learner_bytes(a, iface) -> int:
    """An estimate (from above) of the memory the learner and the replay buffer of the `algo` group
    `a` take: parameters with their copies, one update's activations, the buffer's float32 transitions."""
    hidden = [int(h) for h in a.hidden_sizes]
    act = int(iface.action_dim)
    actor = _mlp_params([OBS_DIM_BOUND, *hidden, 2 * act])
    critic = _mlp_params([OBS_DIM_BOUND + act, *hidden, 1])
    values = ACTOR_COPIES * actor + CRITIC_COPIES * critic
    values += ACTIVATION_COPIES * int(a.batch_size) * max(1, updates_per_batch(a)) * sum(hidden)
    values += int(a.buffer_size) * (2 * OBS_DIM_BOUND + act + 3)
    return 4 * values


def machine_bytes() -> int:
    """This machine's physical memory (0 when the OS does not say)."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE")) * int(os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return 0


def _check_memory(a, iface) -> None:
    """Networks, batches and the replay buffer fit in this machine's memory (checked before any of
    it is allocated, or anything written: [10^6, 10^6] hidden units asked torch for terabytes)."""
    need, have = learner_bytes(a, iface), machine_bytes()
    if have and need > have:
        raise ConfigError(f"algo.hidden_sizes={list(a.hidden_sizes)}, algo.batch_size={a.batch_size}, "
                          f"algo.buffer_size={a.buffer_size}: the learner and its replay buffer need ~{need / 2**30:,.1f} "
                          f"GiB, more than this machine's {have / 2**30:,.1f} GiB of memory; allowed: sizes that fit")


store_defaults()   # Hydra composes every config from the dataclasses' defaults (parl.config_schema)
