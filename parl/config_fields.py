"""The one mechanism behind every config group: a dataclass per group is the single source of each
field's default, type, allowed range or choices and one-line doc (`setting`), and build_dataclass
turns a dict (a Hydra group, a run dir's config.yaml, the gymnasium env's arguments) into that
dataclass, keys, types, ranges and choices checked, each error a ConfigError naming the field.
`defaults_of` gives the defaults Hydra composes from (parl.config_schema stores them), `docs_of`
the docs `parl-train --help` lists. Imports OmegaConf only in build_dataclass, so any layer, the
robot runtime's included, may declare fields with it."""
from __future__ import annotations

import dataclasses
import math
import re
import typing



class ConfigError(ValueError):
    """A config value outside what is allowed; the message names the field, the value and the range."""


@dataclasses.dataclass(frozen=True)
class Range:
    """An interval a number must lie in (and be finite)."""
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
UNIT_OPEN = Range(0.0, 1.0, lo_open=True)   # (0, 1]
# numpy seeds its generators with 32-bit unsigned integers.
MAX_SEED = 2**32 - 1
SEED = Range(0, MAX_SEED)
_UNSET = object()


def setting(default, doc: str, range: Range | None = None, choices: tuple | None = None, legacy=_UNSET):
    """A config dataclass field: its default, its one-line doc, the interval a number (each element
    of a list) must lie in or the values it may take, and `legacy`: the value a config written
    before the field existed ran with, where that differs from today's default (parl.config's
    upgrade fills it in)."""
    meta = {"doc": doc, "range": range, "choices": tuple(choices) if choices else None}
    if legacy is not _UNSET:
        meta["legacy"] = legacy
    if isinstance(default, (list, dict)):
        return dataclasses.field(default_factory=lambda d=default: type(d)(d), metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def flat(d, prefix: str = "") -> dict:
    """{dotted field: value} of a nested dict (an empty dict is a value of its own)."""
    out = {}
    if isinstance(d, dict):
        for k, v in d.items():
            out.update(flat(v, f"{prefix}{k}."))
        if not d and prefix:
            out[prefix[:-1]] = {}
    else:
        out[prefix[:-1]] = d
    return out


def _join(prefix: str, name) -> str:
    return f"{prefix}.{name}" if prefix else str(name)


def _fields(cls):
    return {f.name: f for f in dataclasses.fields(cls)}


def defaults_of(cls) -> dict:
    """The field defaults of a config dataclass, nested ones as dicts (what Hydra composes from)."""
    out = {}
    for name, f in _fields(cls).items():
        v = f.default if f.default is not dataclasses.MISSING else f.default_factory()
        out[name] = defaults_of(type(v)) if dataclasses.is_dataclass(v) else (list(v) if isinstance(v, tuple) else v)
    return out


def docs_of(cls, prefix: str = "") -> list[tuple[str, object, str]]:
    """(dotted field, default, doc) of every documented field, nested groups expanded."""
    out = []
    for name, f in _fields(cls).items():
        v = f.default if f.default is not dataclasses.MISSING else f.default_factory()
        if dataclasses.is_dataclass(v):
            out += docs_of(type(v), f"{prefix}{name}.")
        elif f.metadata.get("doc"):
            out.append((f"{prefix}{name}", v, f.metadata["doc"]))
    return out


def legacy_of(cls, prefix: str = "") -> dict[str, object]:
    """dotted field -> the value a config from before the field ran with (setting's `legacy`)."""
    out = {}
    for name, f in _fields(cls).items():
        v = f.default if f.default is not dataclasses.MISSING else f.default_factory()
        if dataclasses.is_dataclass(v):
            out.update(legacy_of(type(v), f"{prefix}{name}."))
        elif "legacy" in f.metadata:
            out[f"{prefix}{name}"] = f.metadata["legacy"]
    return out


def check_settings(prefix: str, obj) -> None:
    """Each field of `obj` inside its `setting` range (every number of a list field, nested ones too) and among its
    choices; None passes where the field's type is Optional."""
    hints = typing.get_type_hints(type(obj))
    for name, f in _fields(type(obj)).items():
        v, r, choices = getattr(obj, name), f.metadata.get("range"), f.metadata.get("choices")
        if dataclasses.is_dataclass(v):
            check_settings(_join(prefix, name), v)
            continue
        if v is None and type(None) in typing.get_args(hints[name]):
            continue
        if choices is not None and v not in choices:
            raise ConfigError(f"{_join(prefix, name)}={v!r}: allowed: {', '.join(map(str, choices))}")
        if r is None:
            continue
        for k, x in _elements(_join(prefix, name), v):
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not r.holds(x):
                raise ConfigError(f"{k}={x!r}: allowed range {r}")


def _elements(key: str, v):
    """(key[i][j], x) of every number of a (nested) list field; (key, v) of a scalar."""
    if isinstance(v, (list, tuple)):
        for i, x in enumerate(v):
            yield from _elements(f"{key}[{i}]", x)
    else:
        yield key, v


def _given(values: dict, field: str):
    key, _, index = field.partition("[")
    v = values.get(key)
    try:
        return v[int(index.rstrip("]"))] if index else v
    except (TypeError, IndexError, KeyError, ValueError):
        return v


def build_dataclass(prefix: str, cls, values: dict):
    """cls(**values), validated. Keys and types: OmegaConf's structured config of the dataclass
    (OmegaConf.structured(cls) merged with values: unknown keys and values that do not convert to
    the field's type raise); ranges: cls.validate(). Errors are ConfigErrors naming
    `prefix.field`. A field `values` lacks takes its `legacy` value where its setting declares one
    (a config written before the field existed), else its default. Tuple fields are ListConfigs to OmegaConf (any length; validate() checks it)
    and become tuples again here, so the object is the one cls(...) builds (OmegaConf.to_object
    would leave lists)."""
    # deferred: the field declarations (setting, Range) are imported by the robot runtime's
    # dataclasses (parl.tasks.base.ObsScale), which loads no OmegaConf
    from omegaconf import OmegaConf
    from omegaconf.errors import ConfigKeyError, OmegaConfBaseException

    types = typing.get_type_hints(cls)
    hints = {f.name: types[f.name] for f in dataclasses.fields(cls)}
    groups = {k: h for k, h in hints.items() if isinstance(h, type) and dataclasses.is_dataclass(h)}
    if not hasattr(values, "items"):
        raise ConfigError(f"{prefix or 'config'}={values!r}: expected a group of fields ({', '.join(hints)})")
    given = {k: v for k, v in values.items() if k not in groups}   # nested groups: built below, each by its class
    for f in dataclasses.fields(cls):   # a field an older config lacks: the value its runs had
        if f.name not in given and "legacy" in f.metadata:
            given[f.name] = f.metadata["legacy"]
    try:
        node = OmegaConf.merge(OmegaConf.structured(cls), given)
    except ConfigKeyError as e:
        raise ConfigError(f"{_join(prefix, e.key)}: unknown field{f' of {prefix}' if prefix else ''}; "
                          f"allowed fields: {', '.join(hints)}") from None
    except OmegaConfBaseException as e:   # ValidationError: the value does not convert to the type
        field, why = str(getattr(e, "full_key", "") or ""), str(e).splitlines()[0]   # no full_key/object_type lines
        top = re.split(r"[.\[]", field)[0]
        if top not in hints:
            raise ConfigError(f"{prefix}: {why}") from None
        want = hints[top].__name__ if isinstance(hints[top], type) else str(hints[top]).replace("typing.", "")
        raise ConfigError(f"{_join(prefix, field)}={_given(values, field)!r}: expected {want} ({why})") from None
    kw = OmegaConf.to_container(node)
    for k, hint in hints.items():
        if typing.get_origin(hint) is tuple:
            kw[k] = tuple(kw[k])
    for k, hint in groups.items():
        v = values.get(k, None)
        kw[k] = build_dataclass(_join(prefix, k), hint, {} if v is None else v)
    try:
        obj = cls(**kw)
    except (TypeError, ValueError) as e:
        raise ConfigError(f"{prefix}: {e}") from None
    check_settings(prefix, obj)
    if hasattr(obj, "validate"):
        try:
            obj.validate()
        except ConfigError:
            raise
        except (TypeError, ValueError) as e:
            raise ConfigError(_prefixed(prefix, str(e))) from None
    return obj


def _prefixed(prefix: str, msg: str) -> str:
    """A dataclass's own message in the names the user writes: `task.reward_scale=nan: ...` from
    TaskConfig.validate is `env.task.reward_scale=nan: ...` under env.task (every mention of its
    fields, as in `task.success_hold=2 must be < task.timeout=1`); other messages get `prefix: `."""
    last = prefix.rsplit(".", 1)[-1]
    if prefix != last and msg.startswith(last + "."):
        return re.sub(rf"(?<![\w.]){re.escape(last)}\.", prefix + ".", msg)
    return f"{prefix}: {msg}"
