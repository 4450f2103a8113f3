"""Every default is written once: in its group's dataclass (parl.config_fields.setting). A value in
a group's YAML file under conf/ that merely repeats the dataclass default fails here (a planted
one is found); presets (experiment/, tuned/, tuned_set/, debug/) set values on purpose and are
not checked. The composed defaults are the dataclasses' (nothing lost in the move)."""
from __future__ import annotations

from pathlib import Path

from omegaconf import OmegaConf

from parl.config_schema import action_defaults, parl_defaults, task_defaults

ROOT = Path(__file__).resolve().parents[1]
CONF = ROOT / "conf"
TASK_SELECTORS = ("name", "cls")


def references() -> dict[str, dict]:
    """conf file -> the defaults its values are compared with."""
    d, t = parl_defaults(), task_defaults()
    top = {k: v for k, v in d.items() if k not in ("algo", "eval", "logger", "env")}
    refs = {"config.yaml": top, "env/peg_in_hole.yaml": d["env"]}
    refs.update({f"algo/{f.name}": d["algo"] for f in (CONF / "algo").glob("*.yaml")})
    refs.update({f"eval/{f.name}": d["eval"] for f in (CONF / "eval").glob("*.yaml")})
    refs.update({f"logger/{f.name}": d["logger"] for f in (CONF / "logger").glob("*.yaml")})
    for f in (CONF / "action").glob("*.yaml"):   # @package _global_: the values sit under `action`
        refs[f"action/{f.name}"] = {"action": action_defaults()[f.stem]}
    for f in (CONF / "task").glob("*.yaml"):
        name = OmegaConf.load(f).get("name", None) or "peg_in_hole"
        refs[f"task/{f.name}"] = t[name]
    return refs


def repeats(node: dict, ref: dict, prefix: str = "") -> list[str]:
    """Dotted keys of `node` whose value equals the default in `ref`."""
    out = []
    for k, v in node.items():
        if k in ("defaults", "hydra", *TASK_SELECTORS) and prefix in ("", "action.") or k not in ref:
            continue
        if isinstance(v, dict) and isinstance(ref[k], dict):
            out += repeats(v, ref[k], f"{prefix}{k}.")
        elif (list(v) if isinstance(v, (list, tuple)) else v) == \
                (list(ref[k]) if isinstance(ref[k], (list, tuple)) else ref[k]) and type(v) is type(ref[k]):
            out.append(f"{prefix}{k}")
        elif isinstance(v, (int, float)) and not isinstance(v, bool) and isinstance(ref[k], (int, float)) \
                and float(v) == float(ref[k]):
            out.append(f"{prefix}{k}")
    return out


def load(rel: str) -> dict:
    return OmegaConf.to_container(OmegaConf.load(CONF / rel), resolve=False) or {}


def test_no_group_file_repeats_a_dataclass_default():
    found = {rel: r for rel, ref in references().items() if (r := repeats(load(rel), ref))}
    assert found == {}, f"YAML values that repeat their dataclass default (delete them): {found}"


def test_a_planted_repeat_is_found(tmp_path):
    ref = parl_defaults()["algo"]
    assert repeats({"lr": 3.0e-4, "gamma": 0.9, "hidden_sizes": [256, 256]}, ref) == ["lr", "hidden_sizes"]
    assert repeats({"tau": 0.005}, ref) == ["tau"] and repeats({"batch_size": 256.0}, ref) == ["batch_size"]
    assert repeats({"controller": {"damping_ratio": 1.0, "rot_damping": 3.0}}, parl_defaults()["env"]) == \
        ["controller.damping_ratio"]


def test_an_interfaces_defaults_are_its_config_classs():
    """Each shipped interface declares its action fields in its config_cls; the composed defaults
    are that class's (null-defaulted ones, computed by the interface, left out) and the class's
    reference bounds; the constructor's signature holds none of them."""
    import inspect

    from parl.config_fields import defaults_of
    from parl.interfaces import interface_class
    for name, node in action_defaults().items():
        cls = interface_class(name, None)
        own = {k: v for k, v in defaults_of(cls.config_cls).items() if v is not None}
        assert node == {"name": name, **own, "reference_bounds": list(cls.reference_bounds)}, name
        assert list(inspect.signature(cls.__init__).parameters) == ["self", "physics_dt", "fields"], name
    assert repeats({"action": {"max_speed": 0.03, "decision_period": 0.02}}, {"action": action_defaults()["tcp_vel"]}) \
        == ["action.max_speed"]
    assert repeats({"action": {"reference_bounds": ["v_max", "l_max"]}}, {"action": action_defaults()["apf"]}) \
        == ["action.reference_bounds"]


def test_the_composed_defaults_are_the_dataclasses():
    from parl.agents.sac_config import SACConfig
    from parl.config import compose
    from parl.config_fields import defaults_of
    cfg = compose(["~experiment", "algo=sac", "action=tcp_vel", "tuned_set=none"], check=False)
    algo = OmegaConf.to_container(cfg.algo)
    tuned = load("tuned/tcp_vel/base.yaml")   # the method's learner values, applied over the defaults
    want = {k: v for k, v in {**defaults_of(SACConfig), **tuned}.items() if k != "cls"}   # unset: left out
    assert algo == want
    assert OmegaConf.to_container(cfg.eval) == parl_defaults()["eval"]
    assert OmegaConf.to_container(cfg.env.controller) == parl_defaults()["env"]["controller"]
    assert OmegaConf.to_container(cfg.env.task) == task_defaults()["peg_in_hole"]


def help_fields() -> list[tuple[str, object, str]]:
    """(field, default, doc) of every field `parl-train --help` must list (tests/test_entry_points.py
    runs it and checks each)."""
    from parl.agents.sac_config import SACConfig
    from parl.config_fields import docs_of
    from parl.config_schema import TopConfig
    from parl.evaluation.config import EvalConfig
    from parl.training.loggers import LoggerConfig
    from parl.config_schema import shipped_interface_configs
    return docs_of(TopConfig) + docs_of(SACConfig, "algo.") + docs_of(EvalConfig, "eval.") + \
        docs_of(LoggerConfig, "logger.") + [f for prefix, cls in ENV_GROUPS().items() for f in docs_of(cls, prefix)] + \
        [f for cls in shipped_interface_configs().values() for f in docs_of(cls, "action.")]


def ENV_GROUPS() -> dict[str, type]:
    """The env groups --help documents (the default task's config for env.task)."""
    from parl.control.reference import ReferenceBounds
    from parl.sim.impedance import ImpedanceGains
    from parl.tasks.base import ObsScale
    from parl.tasks.registry import builtin_config_class
    return {"env.task.": builtin_config_class("peg_in_hole"), "env.controller.": ImpedanceGains,
            "env.bounds.": ReferenceBounds, "env.obs_scale.": ObsScale}


def test_every_env_and_action_field_declares_its_doc_and_range_in_its_dataclass():
    """env.task (every shipped task's), env.controller, env.bounds, env.obs_scale and each shipped
    interface's action fields: each field a `setting` with its doc, and each number with its
    range, so --help and the range check read the same declaration."""
    import dataclasses
    import typing

    from parl.config_schema import shipped_interface_configs
    from parl.tasks.registry import BUILTIN, builtin_config_class
    groups = {**ENV_GROUPS(), **{f"env.task ({name})": builtin_config_class(name) for name in BUILTIN},
              **{f"action ({name})": cls for name, cls in shipped_interface_configs().items()}}
    assert sorted(shipped_interface_configs()) == ["apf", "tcp_pose", "tcp_vel", "vices"]
    for prefix, cls in groups.items():
        hints = typing.get_type_hints(cls)
        for f in dataclasses.fields(cls):
            assert f.metadata.get("doc"), f"{prefix}{f.name}: no doc"
            numeric = hints[f.name] in (float, int) or "float" in str(hints[f.name])
            if numeric and hints[f.name] is not bool:
                assert f.metadata.get("range") is not None, f"{prefix}{f.name}: no range"


def test_the_shipped_tasks_config_classes_are_known_without_their_simulator():
    from parl.tasks.registry import BUILTIN, builtin_config_class, task_class
    for name in BUILTIN:
        assert builtin_config_class(name) is task_class(name).config_cls, name

