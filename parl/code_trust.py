"""Which code a config may import.

Config fields name code that building a run imports (CODE_FIELDS): `action.cls` (an interface
class), `algo.cls` (a learner factory), `env.task.cls` (a task class), each the dotted-path half
of one plugin mechanism (parl.plugins). A config the user composed (parl.main's command line over
conf/ and the Hydra search path) is the user's own, so the names in it are trusted. A config read
from a file (a checkpoint, a run dir's config.yaml, shared by someone else) is data: it may name
parl's own code only, unless the user names the module too, with `--allow-code MODULE` on the tool
or PARL_ALLOW_CODE=mod1,mod2 in the environment. Trusted names live in that environment variable,
so the processes a run starts (collector workers, loky jobs) inherit them.

Every import of a config-named object goes through :func:`import_object`.
"""
from __future__ import annotations

import importlib
import os
from typing import Iterable

ENV_VAR = "PARL_ALLOW_CODE"
BUILTIN = "parl"          # parl's own modules are always allowed
# config paths that name code (a stored config of an older run may name its learner by
# algo._target_ instead: parl.agents.learner.learner_choice reads it as algo.cls, checked alike)
CODE_FIELDS = ("action.cls", "algo.cls", "env.task.cls")
# list fields whose dotted entries name code: eval.metrics (a metric outside parl; a bare name is a registered one)
CODE_LISTS = ("eval.metrics",)


class UntrustedCode(ValueError):
    """A config read from a file names code outside parl that the user did not allow."""


def allowed() -> list[str]:
    """The module names (or dotted prefixes) this process may import besides parl's own."""
    return [n for n in os.environ.get(ENV_VAR, "").split(",") if n.strip()]


def allow(names: Iterable[str]) -> None:
    """Trust these dotted names (modules, or objects inside them) for this process and the ones it
    starts. Empty names are ignored."""
    have = allowed()
    new = [str(n).strip() for n in names if n and str(n).strip() and str(n).strip() not in have]
    if new:
        os.environ[ENV_VAR] = ",".join(have + new)


def code_names(cfg) -> dict[str, str]:
    """'group.field' -> dotted name, for each code-naming field set in ``cfg`` (a mapping or a
    DictConfig)."""
    out = {}
    for path in CODE_FIELDS:
        node = cfg
        for key in path.split("."):
            node = node.get(key, None) if hasattr(node, "get") else None
        if node:
            out[path] = str(node)
    for path in CODE_LISTS:
        node = cfg
        for key in path.split("."):
            node = node.get(key, None) if hasattr(node, "get") else None
        for i, entry in enumerate(node or ()):
            if "." in str(entry):
                out[f"{path}[{i}]"] = str(entry)
    return out


def trust_config(cfg) -> None:
    """Mark the code names of a config the user composed as trusted (parl.main, before building)."""
    allow(code_names(cfg).values())


def is_allowed(dotted: str) -> bool:
    """True when ``dotted`` is parl's own or lies under a name the user allowed."""
    return any(dotted == p or dotted.startswith(p + ".") for p in (BUILTIN, *allowed()))


def check(field: str, dotted: str) -> None:
    """UntrustedCode naming the field unless importing ``dotted`` is allowed."""
    if not is_allowed(dotted):
        module = dotted.rpartition(".")[0] or dotted
        raise UntrustedCode(
            f"{field}={dotted!r} names code outside parl in a config that was not composed on this command "
            f"line (a checkpoint's or a run dir's config is data and imports parl's own code only); if you "
            f"trust that code, allow it: --allow-code {module} (or {ENV_VAR}={module})")


class PluginDeclarationError(TypeError):
    """A plugin class declared wrong (a base class's __init_subclass__ raises it as the class is
    defined, so importing its module fails): import_object reports it against the config field."""


def import_object(field: str, dotted: str):
    """The object at ``dotted`` ('package.module.Name'), imported once :func:`check` passes.
    ValueError naming the field when it is refused, not a dotted path, or does not import."""
    check(field, dotted)
    module, _, attr = str(dotted).rpartition(".")
    try:
        if not module:
            raise ImportError("not a dotted path")
        return getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError) as e:
        raise ValueError(f"{field}={dotted!r}: cannot import it ({e}); allowed: a dotted path "
                         "package.module.Name importable from sys.path (PYTHONPATH)") from None
    except PluginDeclarationError as e:
        raise ValueError(f"{field}={dotted!r}: {e}") from None


def add_argument(parser) -> None:
    """`--allow-code MODULE` (repeatable) on a tool that builds runs from their stored configs."""
    parser.add_argument("--allow-code", action="append", default=[], metavar="MODULE",
                        help="trust this module (or dotted prefix) named by a run's stored config "
                             f"(action.cls, algo.cls, env.task.cls) or a policy file's task.cls; "
                             f"parl's own code needs none. Also {ENV_VAR}=a,b")


def apply_arguments(args) -> None:
    """Trust what `--allow-code` named (after parse_args)."""
    allow(getattr(args, "allow_code", None) or [])
