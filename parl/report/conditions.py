"""The condition a run was trained under: its action interface plus whatever of the comparison's
factors it changed from that interface's own settings (reference bounds, decision period,
success reading, learning rate). Runs of one condition are the seeds of one group in the held-out report.

A condition's name is ``<action>`` for an interface as configured, else ``<action>+<variant>``
(the variant grouping of parl.report.load), e.g. ``vices+bounded reference``. The defaults it is
compared with are read from the config tree itself (conf/action/<name>.yaml, conf/algo/sac.yaml
and conf/tuned/<name>/paper_lr.yaml, the learning rates of experiment=confirmatory), so the
report needs no list of its own.
"""
from __future__ import annotations

import functools
import math
from pathlib import Path

import yaml

from parl.paths import CONF_DIR

BOUNDS_LABELS = {(): "workspace only", ("v_max",): "v_max", ("l_max", "v_max"): "bounded reference"}


@functools.lru_cache(maxsize=None)
def _yaml(rel: str) -> dict:
    p = Path(CONF_DIR) / rel
    return yaml.safe_load(p.read_text()) if p.is_file() else {}


def defaults(action: str) -> dict:
    """The interface's own reference bounds, the default success reading and its paper learning rate."""
    act = _yaml(f"action/{action}.yaml").get("action", {})
    algo = _yaml("algo/sac.yaml")
    tuned = _yaml(f"tuned/{action}/paper_lr.yaml").get("algo", {})
    return {"reference_bounds": tuple(sorted(act.get("reference_bounds", []))),
            "decision_period": act.get("decision_period"),
            "success_value": algo.get("success_value", "absorbing"),
            "lr": float(tuned.get("lr", math.nan))}


def variant_parts(config: dict) -> list[str]:
    action = config["action"]["name"]
    d = defaults(action)
    parts = []
    rb = tuple(sorted(config["action"].get("reference_bounds", [])))
    if rb != d["reference_bounds"]:
        parts.append(BOUNDS_LABELS.get(rb, "bounds " + ",".join(rb)))
    dp, dp0 = config["action"].get("decision_period"), d["decision_period"]
    if dp is not None and dp0 is not None and not math.isclose(float(dp), float(dp0), rel_tol=1e-9):
        parts.append(f"decided at {1.0 / float(dp):g} Hz")
    sv = config.get("algo", {}).get("success_value", "terminal")
    if sv != d["success_value"]:
        parts.append(f"{sv} success")
    lr = float(config.get("algo", {}).get("lr", math.nan))
    if not math.isnan(d["lr"]) and not math.isclose(lr, d["lr"], rel_tol=1e-9):
        parts.append(f"lr {lr:g}")
    return parts


def condition(config: dict) -> str:
    """``<action>`` or ``<action>+<variant, ...>`` of a run's resolved config (a plain dict)."""
    parts = variant_parts(config)
    return config["action"]["name"] + ("+" + ", ".join(parts) if parts else "")
