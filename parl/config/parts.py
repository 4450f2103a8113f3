"""Building the env's parts from a composed config: the task (env.task: its class and config
dataclass), the controller's gains, the reference bounds, the observation scales and the action
interface with its fields, each validated by its own declaration; make_env's keyword arguments."""
from __future__ import annotations

import inspect
import math
import typing
from typing import Any

from omegaconf import DictConfig, OmegaConf

from parl.config_fields import ConfigError, build_dataclass
from parl.control.reference import ReferenceBounds
from parl.interfaces import get_interface, interface_class
from parl.interfaces.base import GENERIC_ACTION_FIELDS, check_known_fields
from parl.sim.impedance import ImpedanceGains
from parl.tasks.base import ObsScale
from parl.tasks.registry import task_class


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


def env_parts(cfg):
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
    return env_parts(cfg)[0]
