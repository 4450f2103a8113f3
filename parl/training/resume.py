"""What a run dir holds decides how it continues: the config stored in its checkpoint is the run's
config, never the config.yaml beside it nor the command line. A field that differs (an edited
config.yaml, an override given with `resume=`, a sweep rerun with another value) is refused,
naming the fields, unless `resume_allow` lists it: then the new value is applied and the change
is appended to <run dir>/config_changes.jsonl (field, old and new value, the progress it took
effect at, when), so the run's history says what it ran with.
"""
from __future__ import annotations

import json
import time
from pathlib import Path

from hydra.core.override_parser.overrides_parser import OverridesParser
from omegaconf import DictConfig, OmegaConf

from parl.config_fields import flat  # noqa: F401 - re-exported (tests, older callers)
from parl.config_schema import implied_values

# Top-level fields that do not change what a run computes: a run dir may be continued with other
# values of these (the same keys are left out of sweep subdir names, conf/config.yaml).
NON_IDENTITY = ("resume", "resume_allow", "resume_checkpoint", "progress", "logger", "checkpoint_every_s")
CHANGES_FILE = "config_changes.jsonl"
ABSENT = "<absent>"


class ResumeRefused(ValueError):
    """A run dir that cannot be continued with the config given; the message names the fields."""


def identity_fields(d: dict) -> dict:
    return {k: v for k, v in flat(d).items() if k.split(".")[0] not in NON_IDENTITY}


def differing_fields(old: dict, new: dict) -> dict[str, tuple]:
    """{field: (old value, new value)} of the fields that differ, NON_IDENTITY left out."""
    fo, fn = identity_fields(old), identity_fields(new)
    # a field one side lacks (a config of an older parl) is the value it ran with (its legacy
    # value, else its default; parl.config_schema.implied_values), not a difference by itself
    for side, tree in ((fo, old), (fn, new)):
        implied = implied_values(tree)
        for k in set(fo) | set(fn):
            if k not in side and k in implied:
                side[k] = implied[k]
    return {k: (fo.get(k, ABSENT), fn.get(k, ABSENT)) for k in sorted(set(fo) | set(fn))
            if fo.get(k, ABSENT) != fn.get(k, ABSENT)}


def describe(diffs: dict[str, tuple], limit: int = 12) -> str:
    parts = [f"{k}: {o!r} in the run dir, {n!r} now" for k, (o, n) in list(diffs.items())[:limit]]
    more = f" (and {len(diffs) - limit} more)" if len(diffs) > limit else ""
    return "; ".join(parts) + more


def allowed(field: str, allow) -> bool:
    """field is listed in resume_allow, or lies under a listed group (algo.lr under algo)."""
    return any(field == a or field.startswith(f"{a}.") for a in allow)


def merge_allowed(stored: dict, new: dict, allow) -> tuple[dict, dict[str, tuple]]:
    """(the stored config with the allowed differing fields taken from `new`, {field: (old, new)}
    applied). ResumeRefused naming the fields when any other field differs."""
    diffs = differing_fields(stored, new)
    refused = {k: v for k, v in diffs.items() if not allowed(k, allow)}
    if refused:
        raise ResumeRefused(describe(refused))
    out = OmegaConf.create(stored)
    for k, (_, n) in diffs.items():
        if n == ABSENT:
            parent, _, leaf = k.rpartition(".")
            node = OmegaConf.select(out, parent) if parent else out
            node.pop(leaf, None)
        else:
            OmegaConf.update(out, k, n, force_add=True)
    return OmegaConf.to_container(out), diffs


def command_line_fields(cli_cfg: DictConfig, overrides) -> dict:
    """The part of the composed config the command line set: {key: value} of each override that
    names a config key or group (`algo.lr=1e-3`, `+algo.foo=1`, `action=tcp_vel`), the values as
    composed. hydra.* and NON_IDENTITY keys are left out. An override that selects a preset
    (experiment=..., tuned_set=...: no key of its own) makes the whole composed config the
    command line's: `resume=<dir>` with the run's original command line compares it all."""
    out, whole = {}, False
    for o in OverridesParser.create().parse_overrides(list(overrides)):
        key = o.key_or_group
        if key.startswith("hydra") or key.split(".")[0] in NON_IDENTITY or o.is_delete():
            continue
        node = OmegaConf.select(cli_cfg, key, default=ABSENT)
        if isinstance(node, str) and node == ABSENT:
            whole = True
            continue
        out[key] = OmegaConf.to_container(node, resolve=True) if OmegaConf.is_config(node) else node
    if whole:
        full = OmegaConf.to_container(cli_cfg, resolve=True)
        return {k: v for k, v in full.items() if k not in NON_IDENTITY}
    return out


def resume_config(stored: dict, config_yaml: dict | None, cli_fields: dict, allow) -> tuple[dict, dict]:
    """The config a `resume=` run continues with: the checkpoint's (`stored`), with the fields of
    config.yaml and of the command line (cli_fields, which win) that differ applied only when
    `allow` lists them. Returns (config, {field: (old, new)} applied); ResumeRefused otherwise."""
    new = OmegaConf.create(config_yaml if config_yaml is not None else stored)
    for k, v in cli_fields.items():
        OmegaConf.update(new, k, v, force_add=True, merge=False)
    return merge_allowed(stored, OmegaConf.to_container(new), allow)


def record_changes(run_dir, changes: dict, progress: dict) -> None:
    """Append the applied changes (merge_allowed's) to CHANGES_FILE, one JSON line each."""
    if not changes:
        return
    with open(Path(run_dir) / CHANGES_FILE, "a") as f:
        for k, (o, n) in changes.items():
            f.write(json.dumps({"field": k, "old": o, "new": n, **progress,
                                "time": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}, default=str) + "\n")
