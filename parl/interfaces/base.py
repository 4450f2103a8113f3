"""What every action interface provides, and the Transform they all share.

An interface has two halves:
* a numpy `ActionInterface` (the reference law): physical action bounds, decision period, and
  `desired_velocity(p_c, v_c, ctx)` queried at the reference rate, with `ctx` a LawContext (the
  goal estimate and the controller's settable gains; parl.interfaces.context), never the
  simulator. It is shared with deployment, so it knows nothing about torch or MuJoCo.
* `InterfaceTransform`, a TorchRL Transform that maps the policy's action in [-1, 1] affinely
  onto the physical bounds (inverse direction) and derives the interface's own observations from
  the base env's `last_action` (forward direction). Stateless, so it works on batched envs.
  It lives in parl.interfaces.transform (the package's only TorchRL import), which imports this
  module and not the reverse; the package parl.interfaces loads it on first access.
"""
from __future__ import annotations

import abc
import dataclasses
from typing import TYPE_CHECKING

import numpy as np

from parl.config_fields import POSITIVE, check_settings, setting
from parl.interfaces.context import LawContext
from parl.plugins import Registry, dotted_path

if TYPE_CHECKING:   # annotations only: the numpy laws (and config validation) import no torch
    import torch

INTERFACES: dict[str, type["ActionInterface"]] = {}
# `action.name` / `action.cls`, the plugin mechanism shared with learners and tasks (parl.plugins)
_PLUGINS = Registry("action", "interface", lambda obj: isinstance(obj, type) and issubclass(obj, ActionInterface),
                    "a subclass of parl.interfaces.ActionInterface", INTERFACES)


def register(name: str):
    """Class decorator: the interface is built by `action.name=<name>` (and `action=<name>` with
    conf/action/<name>.yaml). Importing the module registers it; parl's own modules are imported
    by parl.interfaces, any other one through `action.cls` (interface_class)."""
    def deco(cls):
        _PLUGINS.add(name, cls)
        cls.name = name
        return cls
    return deco


def shipped_interfaces() -> dict[str, type["ActionInterface"]]:
    """name -> class of each interface parl itself ships (registered by parl's own modules; one
    from outside parl, registered in this process through action.cls, is not among them)."""
    return {n: c for n, c in sorted(INTERFACES.items()) if c.__module__.startswith("parl.")}


def _path(cls) -> str:
    return dotted_path(cls)


def interface_class(name: str, cls: str | None = None) -> type["ActionInterface"]:
    """The interface class of `action.name`. With `action.cls` (a dotted path
    'package.module.Class', importable from sys.path / PYTHONPATH) the class is imported first
    (parl.code_trust) and registered as `name`: an interface from outside parl needs no edit of
    parl. ValueError naming the field otherwise."""
    return _PLUGINS.get(name, cls, register=lambda n, obj: register(n)(obj))


REFERENCE_BOUNDS = ("v_max", "l_max")   # the env.bounds an interface's reference may obey (X always)


def check_reference_bounds(value) -> tuple[str, ...]:
    """`action.reference_bounds` as a tuple; ValueError naming the field and what is allowed."""
    names = [value] if isinstance(value, str) else value
    ok = isinstance(names, (list, tuple)) and all(isinstance(n, str) for n in names)
    if not ok or any(n not in REFERENCE_BOUNDS for n in names) or len(set(names)) != len(names):
        raise ValueError(f"action.reference_bounds={value!r}: allowed: a list of distinct names from "
                         f"{list(REFERENCE_BOUNDS)} (possibly empty; the workspace X always applies)")
    return tuple(n for n in REFERENCE_BOUNDS if n in names)


def get_interface(name: str, obs_exclude=(), reference_bounds=None, cls: str | None = None,
                  **kwargs) -> "ActionInterface":
    """Build an interface. obs_exclude: observation keys to drop from its obs_keys (ablations, e.g.
    ("wrench",) for a policy without force-torque input); every key must be one it observes.
    reference_bounds: which of env.bounds' v_max / l_max its reference obeys (None: the
    interface's own default, the paper's; see ActionInterface.reference_bounds).
    cls: the class's dotted path, for an interface parl does not import (interface_class).
    The other keyword arguments go to the class's constructor."""
    iface = interface_class(name, cls)(**kwargs)
    if reference_bounds is not None:
        iface.reference_bounds = check_reference_bounds(reference_bounds)
    drop = tuple(obs_exclude or ())
    bad = [k for k in drop if k not in iface.obs_keys]
    if bad or len(drop) >= len(iface.obs_keys):
        raise ValueError(f"action.obs_exclude={list(drop)}: allowed: a proper subset of {list(iface.obs_keys)}")
    if drop:
        iface.obs_keys = tuple(k for k in iface.obs_keys if k not in drop)
    return iface


class ActionInterface(abc.ABC):
    """Base numpy reference law. Subclasses set `low`, `high`, `decision_steps`, `ref_every`."""

    name = "base"
    low: np.ndarray
    high: np.ndarray
    decision_steps: int = 16     # physics steps (1 ms) per policy decision
    ref_every: int = 16          # physics steps per reference update
    obs_keys: tuple[str, ...] = ("goal_rel", "wrench")   # what the policy sees, in order
    # Which of env.bounds' v_max / l_max the reference of this interface obeys; the workspace X
    # always applies (reading R3). Subclasses set the paper's bounds for their interface;
    # `action.reference_bounds` overrides (e.g. conf/experiment/shared_reference.yaml).
    reference_bounds: tuple[str, ...] = ("v_max", "l_max")
    # The paper's sizes of the flat observation and of the action, with the default constructor
    # arguments (paper Sec. "Observation Space" / "Action Space"): a declaration written by hand,
    # which the contract tests (test_interfaces, test_gym) check the built env's specs against.
    expected_obs_dim: int
    expected_action_dim: int
    # True when the law sets the controller's translational gains (ctx.gains.set, VICES): the
    # exported policy.json says so and the deployment runtime then commands K and D every tick.
    variable_impedance: bool = False
    # The dataclass of the interface's own `action` fields (parl.config_fields.setting: default,
    # type, range, doc), their one source: the constructor takes them as keywords (configure),
    # Hydra composes their defaults (parl.config_schema.action_defaults), the config check builds
    # it, `parl-train --help` lists its docs. None (an interface from outside parl may leave it):
    # the constructor's signature is its fields, its annotations their types.
    config_cls: type | None = None

    def configure(self, fields: dict):
        """`fields` (the constructor's keywords) as config_cls, every field within its declared
        range or choices; ValueError (ConfigError) naming action.<field> otherwise."""
        check_known_fields(self.name, self.config_cls, fields)
        c = self.config_cls(**fields)
        check_settings("action", c)
        return c

    @property
    def action_dim(self) -> int:
        return int(self.low.shape[0])

    def decode(self, a: np.ndarray) -> np.ndarray:
        """Normalized action in [-1, 1] (clipped) -> physical parameters (affine)."""
        a = np.asarray(a, dtype=float)
        if a.shape != self.low.shape:
            raise ValueError(f"action: shape {a.shape}, expected {self.low.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action: non-finite value {a.tolist()}; allowed: finite values in [-1, 1]")
        t = 0.5 * (np.clip(a, -1.0, 1.0) + 1.0)
        # Convex combination: -1 -> low and +1 -> high exactly; the clip removes rounding overshoot.
        return np.clip(self.low * (1.0 - t) + self.high * t, self.low, self.high)

    def encode(self, x: np.ndarray) -> np.ndarray:
        return 2.0 * (np.asarray(x, dtype=float) - self.low) / (self.high - self.low) - 1.0

    def initial_action(self) -> np.ndarray:
        """The physical action reported as `last_action` right after reset."""
        return 0.5 * (self.low + self.high)

    def begin_decision(self, action: np.ndarray, ctx: LawContext) -> None:
        """Called once per decision with the physical action (already validated)."""
        self.action = np.asarray(action, dtype=float)

    def reset(self, ctx: LawContext) -> None:
        """Episode start: the initial action, the controller's configured gains."""
        self.action = self.initial_action()
        ctx.gains.reset()

    @abc.abstractmethod
    def desired_velocity(self, p_c: np.ndarray, v_c: np.ndarray, ctx: LawContext) -> np.ndarray:
        """Unsaturated reference velocity (m/s) at the tip position p_c (m) and velocity v_c (m/s);
        the bounded reference generator saturates, integrates and constrains it."""

    def extra_observations(self, last_action: torch.Tensor) -> dict[str, torch.Tensor]:
        """Interface-specific observations from the physical last action (batched; a torch tensor
        in training, a float32 numpy array in the deployment runtime: same type out)."""
        return {}

    def extra_observation_dims(self) -> dict[str, int]:
        return {}

    def flat_observation(self, parts) -> np.ndarray:
        """The policy's flat float32 input in numpy (InterfaceTransform's `observation`): the
        entries of `obs_keys` in order, this interface's own derived from parts["last_action"]
        (the float32 physical action now applied), the others read from `parts` (float32 arrays
        keyed by observation name). What the evaluation and the deployment runtime feed the policy."""
        extra = self.extra_observations(parts["last_action"])
        return np.concatenate([extra[k] if k in extra else parts[k] for k in self.obs_keys], axis=-1,
                              dtype=np.float32)

    def describe_observation(self, key: str) -> dict:
        """policy.json's entry for one of the extra observations (`definition`, and `scale` where
        one applies): what a reader of the artifact needs to rebuild it."""
        return {"definition": f"{type(self).__name__}.extra_observations(last_action)[{key!r}]"}


# action fields get_interface itself takes (the others are the interface's own)
GENERIC_ACTION_FIELDS = ("obs_exclude", "reference_bounds", "cls")


def check_known_fields(name: str, config_cls, fields) -> None:
    """ValueError naming the first of `fields` that is neither generic nor a field of config_cls."""
    known = [f.name for f in dataclasses.fields(config_cls)]
    unknown = [k for k in fields if k not in known and k not in GENERIC_ACTION_FIELDS]
    if unknown:
        raise ValueError(f"action.{unknown[0]}: unknown field of action.name={name}; allowed fields: "
                         f"{', '.join([*GENERIC_ACTION_FIELDS, *known])}")


def decision_period_setting(default: float):
    """The `action.decision_period` field every shipped interface declares (its own default)."""
    return setting(default, "seconds between two policy decisions, the action held in between; a whole number "
                   "of 1 ms physics steps (the interface's decision rate is 1 / this)", POSITIVE)


def period_to_steps(name: str, period: float, dt: float) -> int:
    """A period (s) as a whole number of physics steps; clear error otherwise."""
    n = int(round(period / dt)) if np.isfinite(period) else 0
    if n < 1 or abs(n * dt - period) > 1e-9:
        raise ValueError(f"{name}={period}: must be a positive multiple of the physics timestep {dt} s")
    return n


def normalized(x, low: np.ndarray, high: np.ndarray):
    """2 (x - low) / (high - low) - 1 in x's dtype: x a torch tensor (training) or a numpy array
    (deployment runtime); the same float operations either way. A CPU tensor without grad is
    computed in numpy and returned as a tensor: bit-identical (the same IEEE float32 operations,
    tests/test_interfaces.py), and ~4x cheaper on the few elements of one decision, where each
    torch op costs ~5 us (the collector calls this once per decision)."""
    if isinstance(x, np.ndarray):
        return _normalized_np(x, low, high)
    import torch   # x is a tensor: torch is loaded already (a dict lookup)
    if x.device.type == "cpu" and not x.requires_grad:
        return torch.from_numpy(_normalized_np(x.numpy(), low, high))
    return _unit_interval(x, torch.as_tensor(low, dtype=x.dtype, device=x.device),
                          torch.as_tensor(high, dtype=x.dtype, device=x.device))


def _normalized_np(x: np.ndarray, low, high) -> np.ndarray:
    return _unit_interval(x, np.asarray(low, dtype=x.dtype), np.asarray(high, dtype=x.dtype))


def _unit_interval(x, lo, hi):
    # one formula for numpy and torch operands: the numpy path's bit-identity rests on it
    return 2.0 * (x - lo) / (hi - lo) - 1.0
