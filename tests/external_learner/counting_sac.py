"""A learner from outside parl: SAC that counts what the training loop and the exporter call of it
(the seam's methods, parl.agents.learner.Learner), registered as `counting_sac`.

It stands for a user's own learner module: importable through PYTHONPATH, registered by its own
`@register` when imported, named by `algo.cls` in conf/algo/counting_sac.yaml (found through
`hydra.searchpath`). It builds parl's SAC, so a run with it is the run algo=sac gives. Its config
class adds a field of its own (`algo.counted`), declared with its registration.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import List

from parl.agents.registry import register
from parl.agents.sac_config import SACConfig
from parl.agents.sac_learner import SACLearner, make_sac_learner
from parl.config_fields import ConfigError, setting

CALLS: dict[str, int] = {}   # seam method -> how often it was called in this process
SEAM = ("update", "sync_policy", "state_dict", "load_state_dict", "deterministic_policy", "export_description")


@dataclass
class CountingSACConfig(SACConfig):
    """SAC's fields and one of its own, declared with its registration (no parl file names it)."""
    counted: List[str] = setting(list(SEAM), "the seam methods whose calls are counted")

    def validate(self) -> None:
        super().validate()
        unknown = [m for m in self.counted if m not in SEAM]
        if unknown:
            raise ConfigError(f"algo.counted={list(self.counted)}: {unknown[0]!r} is no seam method; "
                              f"allowed: {', '.join(SEAM)}")


class CountingSAC(SACLearner):
    counted: tuple = SEAM

    def __getattribute__(self, name):
        if name in SEAM and name in object.__getattribute__(self, "counted"):
            CALLS[name] = CALLS.get(name, 0) + 1
        return super().__getattribute__(name)


@register("counting_sac", config=CountingSACConfig)
def make_counting_sac(algo, env, device):
    """factory(algo, env, device), as every learner: parl's SAC, counted; `algo` is a CountingSACConfig."""
    sac = make_sac_learner(algo, env, device)
    sac.__class__ = CountingSAC
    sac.counted = tuple(algo.counted)
    return sac
