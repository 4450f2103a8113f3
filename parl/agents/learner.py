"""The learner seam: what the training loop (parl.training.loop) and the exporter (parl.export)
use of a learning algorithm, and nothing more.

A learner is a factory `factory(algo, env, device)` registered under a name (`@register("sac")`),
found as interfaces and tasks are (parl.plugins): `algo.name` picks a registered one, and
`algo.cls` ("package.module.factory") names one outside parl, imported through parl.code_trust
and registered under `algo.name`. `build_learner` calls it with the whole `algo` group, the env
whose specs shape the networks, and the learner device. The factory reads the fields it needs
itself: a group also holds the loop's fields (batch_size, buffer_size, warm-up, frames_per_batch,
...), so the group is not passed as keyword arguments.

Configs of older runs named the factory by its dotted path in `algo._target_` (and before that,
named nothing: all were SAC); `learner_choice` reads them as `algo.name` / `algo.cls`, and
parl.config.upgrade_config rewrites them so.
"""
from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Protocol

from omegaconf import DictConfig, OmegaConf

if TYPE_CHECKING:   # the annotations only: the config layer imports this module without torch
    import torch
    from torch import nn

from parl.config_fields import build_dataclass

from parl.agents.device import DEVICES, resolve_device  # noqa: F401 - the seam's public names
from parl.agents.registry import BUILTIN_CONFIGS, LEARNERS, PLUGINS, config_class, register  # noqa: F401

DEFAULT_LEARNER = "sac"   # a config that names no learner (written before the learner seam) is SAC
# algo._target_ of configs written before algo.name: parl's own factories, by the name they have now
LEGACY_TARGETS = {"parl.agents.sac_learner.make_sac_learner": "sac"}


class Learner(Protocol):
    """A learning algorithm as the loop and the exporter see it.

    policy                the actor on the CPU (a TensorDictModule: observation -> action); it acts
                          in collection and evaluation, and its state is what best.pt keeps.
    collection_policy     what the Collector runs (may be a faster view of `policy`).
    """

    policy: nn.Module
    collection_policy: nn.Module

    def update(self, batch) -> dict[str, torch.Tensor]:
        """One gradient step on a replay batch; detached 0-d tensors to log (no device sync)."""

    def sync_policy(self) -> None:
        """Bring `policy` up to date with the trained weights (after a round of updates)."""

    def state_dict(self) -> dict:
        """Everything a resume needs, as top-level checkpoint entries."""

    def load_state_dict(self, state: dict) -> None:
        """Restore from a checkpoint's entries (the dict state_dict returned, possibly with more keys)."""

    def deterministic_policy(self) -> nn.Module:
        """A plain torch module, observation (B, D) float32 -> action (B, A): the greedy action that
        evaluation runs and parl.export exports (torch.export: no TorchRL inside)."""

    def export_description(self) -> dict:
        """policy.json "policy" fields describing what deterministic_policy computes."""


def build_learner(algo, env, device: torch.device | str = "cpu") -> Learner:
    """The learner of the `algo` config group (its factory, learner_factory), built on `env`'s specs;
    the factory receives the group as its learner's config dataclass (algo_config)."""
    import torch
    factory = learner_factory(algo)
    return factory(algo_config(algo), env, torch.device(device))


def algo_config(algo):
    """The `algo` group (a dict, a DictConfig, or already its dataclass) as the dataclass the learner
    it names registered its fields with (parl.agents.registry.config_class), validated: keys, types,
    ranges and choices, each error a ConfigError naming algo.<field>. A field the group lacks (a
    config of an older parl) takes the value such runs had (parl.config_fields.setting's legacy),
    else its default."""
    if dataclasses.is_dataclass(algo):
        return algo
    choice = learner_choice(algo)
    if choice.get("cls") or choice["name"] not in BUILTIN_CONFIGS:
        learner_factory(algo)   # imports (algo.cls) and registers it, so its config class is known
    values = OmegaConf.to_container(algo, resolve=True) if isinstance(algo, DictConfig) else dict(algo)
    values.pop("_target_", None)
    values.update(choice)
    return build_dataclass("algo", config_class(values["name"]), values)


def learner_choice(algo) -> dict:
    """{"name": ..., "cls": ... (when set)}: what `algo` names as its learner. An older config's
    `algo._target_` (without algo.name) reads as parl's learner of that factory (LEGACY_TARGETS),
    any other dotted path as algo.cls under that path as its name; no learner named at all is
    DEFAULT_LEARNER."""
    if dataclasses.is_dataclass(algo):   # already the learner's config (algo_config)
        return {"name": algo.name, **({"cls": str(algo.cls)} if getattr(algo, "cls", None) else {})}
    name, cls, target = algo.get("name", None), algo.get("cls", None), algo.get("_target_", None)
    if name is None and target is not None:
        target = str(target)
        return {"name": LEGACY_TARGETS[target]} if target in LEGACY_TARGETS else {"name": target, "cls": target}
    return {"name": str(name or DEFAULT_LEARNER), **({"cls": str(cls)} if cls else {})}


def learner_factory(algo):
    """The factory `algo.name` (and `algo.cls`, imported through parl.code_trust: a file-read
    config imports parl's own code only) names. ValueError naming the field."""
    choice = learner_choice(algo)   # parl's own learners register when first named (registry.SHIPPED)
    return PLUGINS.get(choice["name"], choice.get("cls"))
