"""The learners a config can name by `algo.name`: LEARNERS, filled by `@register(name)` on a
learner factory when its module is imported (parl's own: parl.agents.sac_learner), or through
`algo.cls` for one outside parl (parl.agents.learner.learner_factory). The registry is
parl.plugins', as for interfaces and tasks. Apart from parl.agents.learner, which imports the
learners parl ships, so that a learner's module imports this one without a cycle."""
from __future__ import annotations

import importlib
from typing import Callable

from parl.agents.sac_config import SACConfig
from parl.plugins import Registry

LEARNERS: dict[str, Callable] = {}
# parl's own learners: name -> the module that registers it (imported when the name is first looked up)
SHIPPED = {"sac": "parl.agents.sac_learner"}


def _builtin(name: str | None) -> None:
    if name in SHIPPED:
        importlib.import_module(SHIPPED[name])


PLUGINS = Registry("algo", "learner", callable, "a learner factory factory(algo, env, device)", LEARNERS,
                   builtin=_builtin, shipped=tuple(SHIPPED))
# learner name -> the dataclass of its `algo` fields (defaults, ranges, docs: parl.config_fields.setting)
CONFIGS: dict[str, type] = {}
# parl's own learners' config classes, known without importing the learners (torchrl, tensordict:
# seconds), so a config is validated, and a bad one refused, before any of that is imported
BUILTIN_CONFIGS: dict[str, type] = {"sac": SACConfig}


def register(name: str, config: type | None = None):
    """Decorator of a learner factory `factory(algo, env, device) -> Learner`: `algo.name=<name>`
    builds it (conf/algo/<file>.yaml sets the name). `config`: the dataclass of its `algo` fields,
    which the run's `algo` group is validated into and the factory receives; default SAC's
    (parl.agents.sac_config.SACConfig), whose fields the training loop reads too."""
    def deco(factory):
        PLUGINS.add(name, factory)
        if config is not None:
            CONFIGS[name] = config
        return factory
    return deco


def config_class(name: str) -> type:
    """The dataclass of the `algo` fields of the learner registered as `name`."""
    return CONFIGS.get(name) or BUILTIN_CONFIGS.get(name, SACConfig)
