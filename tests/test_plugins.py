"""Interfaces, learners and tasks are found by one mechanism (parl.plugins.Registry): a name, or
a dotted path in `<group>.cls` that parl.code_trust gates, with the same errors for each kind."""
from __future__ import annotations

import pytest
from omegaconf import OmegaConf

from parl.code_trust import UntrustedCode
from parl.plugins import Registry


def kinds():
    from parl.agents import registry as learners
    from parl.agents.learner import learner_factory
    from parl.interfaces import base as interfaces
    from parl.tasks import registry as tasks
    from parl.tasks.base import TASKS
    return {"action": (interfaces._PLUGINS, interfaces.INTERFACES, interfaces.interface_class),
            "algo": (learners.PLUGINS, learners.LEARNERS,
                     lambda name, cls=None: learner_factory(OmegaConf.create({"name": name, "cls": cls}))),
            "env.task": (tasks._PLUGINS, TASKS, tasks.task_class)}


@pytest.mark.parametrize("group", ["action", "algo", "env.task"])
def test_each_kind_is_a_registry_over_its_public_dict(group):
    registry, entries, _ = kinds()[group]
    assert isinstance(registry, Registry) and registry.entries is entries and registry.group == group


@pytest.mark.parametrize("group,kind,builtin", [("action", "interface", "apf, tcp_pose, tcp_vel, vices"),
                                                ("algo", "learner", "sac"), ("env.task", "task", "peg_in_hole")])
def test_unknown_names_and_untrusted_paths_say_the_same_for_each_kind(group, kind, builtin, monkeypatch):
    _, _, find = kinds()[group]
    with pytest.raises(ValueError, match=rf"^{group}\.name='nope': unknown {kind}; allowed: {builtin}\b.*"
                                         rf"or any name with {group}\.cls"):
        find("nope")
    monkeypatch.delenv("PARL_ALLOW_CODE", raising=False)
    with pytest.raises(UntrustedCode, match=rf"^{group}\.cls='elsewhere\.Thing' names code outside parl"):
        find("nope", "elsewhere.Thing")


def test_a_name_is_one_entry_and_an_entry_has_one_name():
    reg = Registry("algo", "learner", callable, "a learner factory")
    f, g = (lambda: 1), (lambda: 2)
    assert reg.add("a", f) is f and reg.add("a", f) is f          # registering again: no-op
    with pytest.raises(ValueError, match=r"algo.name='a': already registered for"):
        reg.add("a", g)
    with pytest.raises(ValueError, match=r"algo.cls='m.g': algo.name='a' is already the learner"):
        reg.include("a", "m.g", g)
    with pytest.raises(ValueError, match=r"algo.cls='m.f' registers itself as 'a', not algo.name='b'"):
        reg.include("b", "m.f", f)
    assert reg.include("b", "m.g", g) is g and reg.get("b") is g


def test_a_shipped_plugin_is_imported_when_named_and_listed_before():
    """Registry(builtin=, shipped=): parl's own plugins register on import, so a shipped name not
    imported yet is still listed as allowed, and naming it imports it (builtin(name))."""
    reg = Registry("env.task", "task", callable, "a task", shipped=("lazy",),
                   builtin=lambda name: reg.add(name, f) if name == "lazy" else None)
    f = (lambda: 1)
    with pytest.raises(ValueError, match=r"^env.task.name='nope': unknown task; allowed: lazy, or any name"):
        reg.get("nope")
    assert "lazy" not in reg.entries and reg.get("lazy") is f


def test_a_named_only_registry_names_its_field_and_loads_no_code():
    """Registry(named_only=True) (parl.replay.scripted's policies): the field is `<group>` itself,
    the unknown-name message offers no `<group>.cls`, and a path is refused before anything is imported."""
    reg = Registry("policy", "scripted policy", callable, "a policy", named_only=True)
    f = (lambda: 1)
    reg.add("a", f)
    with pytest.raises(ValueError, match=r"^policy='nope': unknown scripted policy; allowed: a$"):
        reg.get("nope")
    with pytest.raises(ValueError, match=r"^policy='a': already registered for"):
        reg.add("a", lambda: 2)
    with pytest.raises(ValueError, match=r"^policy.cls='os.system': a scripted policy is picked by name only"):
        reg.get("b", "os.system")
    assert reg.get("a") is f and "b" not in reg.entries
