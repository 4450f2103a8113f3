"""The tasks a config can name: `env.task.name` (a task parl ships, or one registered by its
module) or `env.task.cls` (a Task class outside parl, imported through parl.code_trust), one
registry (parl.plugins) as for interfaces and learners; and the robot-state observer of the task
a policy file names (task_observer, for the robot runtime). Apart from parl.tasks.base so that
the contract imports none of the tasks it describes."""
from __future__ import annotations

import importlib
import sys

from parl.plugins import Registry
from parl.tasks.base import OBSERVERS, TASKS, StateObserver, Task, register

DEFAULT_TASK = "peg_in_hole"   # the task of a config, or of a policy file, that names none

# The tasks parl ships: name -> the module that registers it. Imported when named (task_class)
# and peg-in-hole always: a task's metrics join eval.csv's columns once its class is registered,
# so a process imports only the task it runs (peg-in-hole's eval.csv stays as it was).
BUILTIN = {"peg_in_hole": "parl.tasks.peg_in_hole.task",
           "surface_following": "parl.tasks.surface_following.task"}
# each shipped task's config class, in its numpy-only rules module (composing a config imports no simulator)
BUILTIN_CONFIGS = {"peg_in_hole": ("parl.tasks.peg_in_hole.rules", "TaskConfig"),
                   "surface_following": ("parl.tasks.surface_following.rules", "SurfaceFollowingConfig")}


def builtin_config_class(name: str) -> type:
    """The config class of a task parl ships (its task class's config_cls), without importing the task."""
    module, attr = BUILTIN_CONFIGS[name]
    return getattr(importlib.import_module(module), attr)


# `env.task.name` / `env.task.cls`, the plugin mechanism shared with interfaces and learners (parl.plugins)
_PLUGINS = Registry("env.task", "task", lambda obj: isinstance(obj, type) and issubclass(obj, Task),
                    "a subclass of parl.tasks.base.Task", TASKS, builtin=lambda name: _builtin(name),
                    shipped=tuple(BUILTIN))


def task_class(name: str | None, cls_path: str | None = None) -> type[Task]:
    """The Task class named `name`; with cls_path ("package.module.Class"), imports it and
    registers it under `name` first (a task defined outside parl). ValueError naming the field."""
    if cls_path:
        cls = _PLUGINS.load(cls_path)   # refuses code a file-read config names (parl.code_trust)
        name = name or cls.name
        if cls.name != name and name not in TASKS:   # (a name that is another's: include says so)
            raise ValueError(f"env.task.cls={cls_path!r}: the class is the task {cls.name!r}, env.task.name={name!r}")
        return _PLUGINS.include(name, cls_path, cls, register=lambda _, c: register(c))
    return _PLUGINS.get(name or DEFAULT_TASK)


def task_for_config(cfg) -> type[Task]:
    """The registered Task class whose config_cls is type(cfg); else one defined in the config
    class's own module (registered then: a process that unpickled the config, e.g. a collector
    worker, has imported that module but not run the config's task_class)."""
    _builtin(_builtin_of(type(cfg).__module__))
    for cls in TASKS.values():
        if type(cfg) is cls.config_cls:
            return cls
    mod = sys.modules.get(type(cfg).__module__)
    for obj in vars(mod).values() if mod is not None else ():
        if isinstance(obj, type) and issubclass(obj, Task) and getattr(obj, "config_cls", None) is type(cfg):
            return register(obj)
    raise ValueError(f"no registered task takes a {type(cfg).__name__} config; registered: {', '.join(sorted(TASKS))}")


def make_task(task) -> Task:
    """A Task from a Task (returned as is), a task config dataclass, or None (peg-in-hole)."""
    if isinstance(task, Task):
        return task
    if task is None:
        return task_class(DEFAULT_TASK)()
    return task_for_config(task)(task)


def task_observer(name, cls_path=None, field: str = "policy.json task") -> type[StateObserver]:
    """The StateObserver class of the task `name` a policy file names, without the task's simulator
    side (no MuJoCo): a task parl ships (its numpy rules module registers it), one registered in
    this process (the robot owner's own import), or, with cls_path ("package.module.Class", the
    run's env.task.cls), a Task class imported through parl.code_trust: refused unless the user
    allowed its module (--allow-code, PARL_ALLOW_CODE). A name read from a file imports nothing
    else. ValueError naming `field`."""
    if not isinstance(name, str) or not name:
        raise ValueError(f"{field}.name={name!r}: allowed: a task name")
    _builtin_observers()
    if name not in OBSERVERS and cls_path:
        cls = _PLUGINS.load(cls_path, field=f"{field}.cls")   # UntrustedCode (a ValueError) unless allowed
        if cls.name != name:
            raise ValueError(f"{field}.cls={cls_path!r}: the class is the task {cls.name!r}, not {name!r}")
        register(cls)
    if name not in OBSERVERS:
        known = sorted(OBSERVERS)
        raise ValueError(f"{field}.name={name!r}: no registered task with a robot-state observer; allowed: "
                         f"{', '.join(known)} (a task defined outside parl: its policy file names its "
                         f"{field}.cls, imported once allowed with --allow-code MODULE)")
    return OBSERVERS[name]



def _builtin_of(module: str) -> str | None:
    """The shipped task whose package holds `module` (its config's rules module), if any."""
    for name, mod in BUILTIN.items():
        if module.startswith(mod.rpartition(".")[0] + "."):
            return name
    return None


def _builtin(name: str | None = None) -> None:
    import parl.tasks.peg_in_hole.task  # noqa: F401 - registers peg_in_hole
    if name in BUILTIN:
        importlib.import_module(BUILTIN[name])


def _builtin_observers() -> None:
    import parl.tasks.peg_in_hole.rules  # noqa: F401 - registers peg_in_hole's observer (numpy only)
    import parl.tasks.surface_following.target  # noqa: F401 - registers surface_following's (numpy only)
