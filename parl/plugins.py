"""One plugin mechanism for the three kinds of code a run config names: action interfaces
(`action`), learners (`algo`) and tasks (`env.task`).

Each kind has a Registry: `<group>.name` picks an entry (parl's own register when their module is
imported), and `<group>.cls` ("package.module.Name", importable from sys.path) names code outside
parl, which is imported through parl.code_trust (a config read from a file imports parl's own
code only unless the user allows the module), checked to be of the kind, and registered under
`<group>.name`. Every error is a ValueError naming the field and what is allowed.

The scripted reference policies (parl.replay.scripted, `--policy`) are a Registry too, one picked
by name only (`named_only`): no config names their code.
"""
from __future__ import annotations

import inspect
from typing import Any, Callable

from parl.code_trust import import_object

# How a kind's plugin is called, where it may be a plain function: a learner factory as
# factory(algo, env, device) (parl.agents.learner.build_learner). Interfaces and tasks are
# subclasses of their base classes (their Registry's `accepts`).
CALLS = {"algo": ("algo", "env", "device")}


def dotted_path(obj) -> str:
    """'package.module.Name' of a class or function."""
    return f"{obj.__module__}.{obj.__qualname__}"


class Registry:
    """name -> class (or factory) of one kind of plugin.

    group        the config group that names it: "action", "algo", "env.task"
    kind         what an entry is, for messages: "interface", "learner", "task"
    accepts      obj -> bool: what `<group>.cls` may name
    requirement  the same in words, for the message when it fails ("a subclass of ...")
    entries      the dict to keep the entries in (a module's public name for it: INTERFACES, TASKS)
    builtin      builtin(name) imports parl's own plugin of that name, if it ships one (plugins
                 register on import); called before a name is looked up, once it is needed
    shipped      the names builtin can import, listed with the registered ones when a name is unknown
    named_only   entries are picked by name only: no `<group>.cls` loads code of this kind (a CLI
                 choice such as parl.replay.scripted's `--policy`), and messages name the field
                 `<group>` itself
    """

    def __init__(self, group: str, kind: str, accepts: Callable[[Any], bool], requirement: str,
                 entries: dict | None = None, builtin: Callable[[str | None], None] | None = None,
                 shipped: tuple[str, ...] = (), named_only: bool = False):
        self.group, self.kind, self.accepts, self.requirement = group, kind, accepts, requirement
        self.entries: dict[str, Any] = {} if entries is None else entries
        self._builtin, self.shipped = builtin, tuple(shipped)
        self.named_only = bool(named_only)
        self.field = group if named_only else f"{group}.name"   # the field a name is given in

    def add(self, name: str, obj):
        """Register obj under name (again: no-op); ValueError when name is another's."""
        have = self.entries.get(name)
        if have is not None and have is not obj:
            raise ValueError(f"{self.field}={name!r}: already registered for {dotted_path(have)}")
        self.entries[name] = obj
        return obj

    def load(self, path: str, field: str | None = None, name: str | None = None):
        """The object `<group>.cls` names: imported through parl.code_trust, checked to be of the
        kind (check_kind). field: the name messages give the path (default `<group>.cls`); name:
        the `<group>.name` it is for, checked first (check_name), when given."""
        field = field or f"{self.group}.cls"
        obj = import_object(field, str(path))
        if name is not None:
            self.check_name(name, path, obj)
        self.check_kind(obj, path, field)
        return obj

    def check_kind(self, obj, path: str, field: str | None = None) -> None:
        """ValueError unless `obj` is a plugin of this kind: what `accepts` says, and a class or a
        function written in Python (no builtin: `os.system` is callable, but no learner); a function
        or class called as CALLS[group] says must either have registered itself (its module's
        `register`) or be callable with that many positional arguments."""
        field = field or f"{self.group}.cls"
        if not self.accepts(obj) or not (inspect.isclass(obj) or inspect.isfunction(obj)):
            raise ValueError(f"{field}={path!r}: {obj!r} is not {self.requirement}")
        args = CALLS.get(self.group)
        if args is None or any(v is obj for v in self.entries.values()):
            return
        try:
            inspect.signature(obj).bind(*args)   # callable as CALLS says, by position
            callable_so = True
        except (TypeError, ValueError):
            callable_so = False
        if not callable_so:
            raise ValueError(f"{field}={path!r}: {obj!r} is not {self.requirement}: it cannot be called as "
                             f"({', '.join(args)}) and is not registered as a {self.kind}")

    def check_name(self, name: str, path: str, obj) -> None:
        """ValueError unless `<group>.name` may be the name of the loaded `obj`: not another's, and
        not a second name of one already registered."""
        have = self.entries.get(name)
        if have is not None and have is not obj:
            raise ValueError(f"{self.group}.cls={path!r}: {self.group}.name={name!r} is already the {self.kind} "
                             f"{dotted_path(have)}; allowed: a name not registered yet, or the one it is registered under")
        other = next((k for k, v in self.entries.items() if v is obj and k != name), None)
        if other is not None:
            raise ValueError(f"{self.group}.cls={path!r} registers itself as {other!r}, not {self.group}.name={name!r}")

    def include(self, name: str, path: str, obj, register: Callable[[str, Any], Any] | None = None):
        """Register `obj`, loaded from `path`, under name (check_name first), by `register(name,
        obj)`: the kind's own registration (default add)."""
        self.check_name(name, path, obj)
        return (register or self.add)(name, obj)

    def get(self, name: str | None, path: str | None = None, register: Callable[[str, Any], Any] | None = None):
        """The entry of `<group>.name`. With `path` (`<group>.cls`) it is loaded and registered
        under name first (include)."""
        if path:
            if self.named_only:
                raise ValueError(f"{self.group}.cls={path!r}: a {self.kind} is picked by name only "
                                 f"({self.field}); register it from its own module instead")
            return self.include(name, path, self.load(path, name=name), register)
        if self._builtin is not None:
            self._builtin(name)
        if name not in self.entries:
            known = ", ".join(sorted(set(self.entries) | set(self.shipped)))
            if self.named_only:
                raise ValueError(f"{self.field}={name!r}: unknown {self.kind}; allowed: {known}")
            raise ValueError(f"{self.field}={name!r}: unknown {self.kind}; allowed: {known}, "
                             f"or any name with {self.group}.cls naming the {self.kind}'s code (package.module.Name)")
        return self.entries[name]
