"""From a command line to the configs its jobs run: Hydra's compose API over conf/, the flags
that are refused (they unpickle a file), every job of a sweep validated before Hydra creates a
dir, and Hydra's typo messages as one line with the closest names."""
from __future__ import annotations

import difflib
import itertools
import re
from pathlib import Path

from hydra import compose as hydra_compose
from hydra import initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hydra.core.override_parser.overrides_parser import OverridesParser
from omegaconf import DictConfig, OmegaConf

from parl.code_trust import trust_config
from parl.config.validation import validate, validated
from parl.config_fields import ConfigError
from parl.paths import CONF_DIR


def compose(overrides=(), check: bool = True) -> DictConfig:
    """The config `python -m parl.main <overrides>` runs (conf/, Hydra's compose API), validated
    unless check=False."""

    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
            cfg = hydra_compose(config_name="config", overrides=list(overrides))
    finally:
        GlobalHydra.instance().clear()
    trust_config(cfg)   # the caller's own overrides: the code they name is trusted (parl.code_trust)
    if check:
        validate(cfg)
    return cfg


# Hydra flags after which `python -m parl.main` runs no training (help, printing the config, ...).
NO_RUN_FLAGS = ("-h", "--help", "--hydra-help", "-i", "--info", "-c", "--cfg", "-p", "--package", "--resolve",
                 "-sc", "--shell-completion", "--version", "-cp", "--config-path", "-cn", "--config-name",
                 "-cd", "--config-dir")


# Hydra flags that unpickle a file: --experimental-rerun loads <run dir>/.hydra/config.pickle, so
# a planted file runs code, and the run it starts skips parl's checks.
PICKLE_FLAGS = ("--experimental-rerun",)


def refused_flag(args) -> str | None:
    """One line when the command line names a flag that loads a pickle (PICKLE_FLAGS, or any
    prefix argparse would expand to one: `--exp`), None otherwise."""
    for a in args:
        if a == "--":
            break
        flag = a.split("=", 1)[0]
        if len(flag) > 2 and flag.startswith("--") and any(f.startswith(flag) for f in PICKLE_FLAGS):
            return (f"{flag}: Hydra's rerun unpickles a run dir's .hydra/config.pickle, and a pickle can run any "
                    "code: continue a run with resume=<run dir>, or rerun its command line (<run dir>/.hydra/"
                    "overrides.yaml)")
    return None


def check_command_line(args) -> str | None:
    """The first ConfigError message of the runs `python -m parl.main <args>` would start, None
    when every one validates: checked before Hydra creates a run or sweep dir, so a bad value
    leaves nothing behind. Each job of a multirun (-m; the basic sweeper's expansion of `a=1,2`)
    is checked. Not checked here (None): `resume=` (its config is the checkpoint's, checked when
    read), help and config-printing flags, and command lines Hydra itself refuses (Hydra says why)."""


    args = list(args)
    if any(a.split("=")[0] in NO_RUN_FLAGS for a in args):
        return None
    multirun = "-m" in args or "--multirun" in args
    # hydra.* overrides are Hydra's, except the search path: a config group outside conf/ (an
    # external learner, task or interface) composes only with it
    overrides = [a for a in args if not a.startswith("-") and (not a.lstrip("+~").startswith("hydra")
                                                              or a.lstrip("+").startswith("hydra.searchpath="))]
    try:
        parsed = OverridesParser.create().parse_overrides(overrides)
        if any(o.key_or_group == "resume" and o.value() is not None for o in parsed):
            return None
        choices = []
        for o in parsed:
            key = o.get_key_element()
            if o.key_or_group == "hydra.searchpath":   # Hydra's own key: passed through as written
                choices.append([next(a for a in overrides if a.lstrip("+").startswith("hydra.searchpath="))])
                continue
            if o.is_sweep_override():
                if not (multirun and o.is_discrete_sweep()):
                    return None
                choices.append([f"{key}={v}" for v in o.sweep_string_iterator()])
            else:
                choices.append([f"{key}={o.get_value_element_as_str()}"])
    except Exception:   # noqa: BLE001 - Hydra reports a command line it cannot parse itself
        return None
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
            for job in itertools.product(*choices):
                try:
                    cfg = hydra_compose(config_name="config", overrides=list(job))
                except Exception as e:   # noqa: BLE001 - a typo gets one line; anything else Hydra's own message
                    return hydra_typo(str(e))
                trust_config(cfg)   # composed from the user's own command line and config dirs
                try:
                    validated(cfg)
                except ConfigError as e:
                    return f"{e}" + (f" (job {','.join(job)})" if multirun and len(choices) else "")
    finally:
        GlobalHydra.instance().clear()
    return None


def _config_keys() -> list[str]:
    """Every dotted key of the default config (and its groups' names), for suggestions; inside
    check_command_line's Hydra context."""

    cfg = hydra_compose(config_name="config")
    keys: list[str] = []

    def walk(node, prefix):
        for k, v in node.items():
            key = f"{prefix}{k}"
            keys.append(key)
            if OmegaConf.is_dict(v):
                walk(v, key + ".")

    walk(cfg, "")
    return list(dict.fromkeys(keys + sorted(d.name for d in Path(CONF_DIR).iterdir() if d.is_dir())))


def hydra_typo(message: str) -> str | None:
    """One line, with the closest names, for Hydra's message about an unknown key or group option
    (`acton=apf`, `action=apff`, `algo.lrr=1`); None for any other message (Hydra reports it)."""

    key = re.search(r"Could not override '([^']+)'", message) or re.search(r"Key '([^']+)' is not in struct", message)
    option = re.search(r"Could not find '([^']+)/([^'/]+)'", message)
    if option:
        group, name = option.groups()
        folder = Path(CONF_DIR) / group
        allowed = sorted(f.stem for f in folder.glob("*.yaml")) if folder.is_dir() else []
        near = difflib.get_close_matches(name, allowed, n=2)
        return (f"{group}={name}: no such option of {group}" + (f"; did you mean {' or '.join(near)}?" if near else "")
                + (f" (allowed: {', '.join(allowed)})" if allowed else ""))
    if key:
        name = key.group(1)
        near = difflib.get_close_matches(name, _config_keys(), n=2, cutoff=0.6)
        return (f"{name}: no such field or group" + (f"; did you mean {' or '.join(near)}?" if near else "")
                + " (a new field needs +: +" + name + "=...; parl-train --help lists the fields)")
    return None
