"""The condition a run was trained under: its action interface plus whatever of the comparison's
factors it changed from that interface's own settings (reference bounds, decision period,
success reading, learning rate). Runs of one condition are the seeds of one group in the held-out report.

A condition's name is ``<action>`` for an interface as configured, else ``<action>+<variant>``
(the variant grouping of parl.report.load), e.g. ``vices+bounded reference``. The defaults it is
compared with are the declarations themselves: the interface's reference bounds and its config
class's decision period (parl.interfaces; an interface parl does not ship has none here, so no
variant of those), SAC's success reading (parl.agents.sac_config: its default, and its legacy
value for a config written before the field), and the learning rates of experiment=confirmatory
(conf/tuned/<name>/paper_lr.yaml); the report needs no list of its own.
"""
from __future__ import annotations

import functools
import math
from pathlib import Path

import yaml

from parl.agents.sac_config import SACConfig
from parl.config_fields import defaults_of, legacy_of
from parl.interfaces.base import shipped_interfaces
from parl.paths import CONF_DIR

BOUNDS_LABELS = {(): "workspace only", ("v_max",): "v_max", ("l_max", "v_max"): "bounded reference"}


@functools.lru_cache(maxsize=None)
def _yaml(rel: str) -> dict:
    p = Path(CONF_DIR) / rel
    return yaml.safe_load(p.read_text()) if p.is_file() else {}


def defaults(action: str) -> dict:
    """The interface's own reference bounds and decision period, the default success reading and
    its paper learning rate."""
    cls = shipped_interfaces().get(action)   # an interface from outside parl: no defaults of parl's
    own = defaults_of(cls.config_cls) if cls is not None and cls.config_cls is not None else {}
    tuned = _yaml(f"tuned/{action}/paper_lr.yaml").get("algo", {})
    return {"reference_bounds": tuple(sorted(cls.reference_bounds)) if cls is not None else (),
            "decision_period": own.get("decision_period"),
            "success_value": _yaml("algo/sac.yaml").get("success_value", defaults_of(SACConfig)["success_value"]),
            "lr": float(tuned.get("lr", math.nan))}


# a config written before algo.success_value existed ran with this reading
LEGACY_SUCCESS_VALUE = legacy_of(SACConfig)["success_value"]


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
    sv = config.get("algo", {}).get("success_value", LEGACY_SUCCESS_VALUE)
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
