"""The config every documented entry point composes is the one recorded before the per-method
learner values moved into one folder per method (conf/tuned/<action>/) and the learner became a
registered plugin (algo.name / algo.cls, parl.plugins): every action x experiment x tuned_set
(and each algo group) composes to the recorded config, up to parl.config.upgrade_config, the
mapping a stored config of an older run goes through when it is resumed. So every old run dir
still resumes, and no run changes. Since every default is declared once in its dataclass (issue
#49), a composed config also writes out the fields the group files left to their defaults (the
task's geometry and noise, the logger's project and mode): each must be the value the record's run
had (parl.config_schema.implied_values), and nothing recorded may change.

tests/data/composed_configs.json was written from the tree before that change by
`python tests/test_composed_configs.py --record tests/data/composed_configs.json` (as it
composed then: `algo._target_` named the learner).
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
from omegaconf import OmegaConf

ROOT = Path(__file__).resolve().parents[1]
CONF = ROOT / "conf"
RECORD = ROOT / "tests" / "data" / "composed_configs.json"
ACTIONS = sorted(p.stem for p in (CONF / "action").glob("*.yaml"))
# None: no preset given (the default experiment=quick); "~experiment": none at all
EXPERIMENTS = [None, "~experiment", *sorted(p.stem for p in (CONF / "experiment").glob("*.yaml"))]
TUNED_SETS = [None, *sorted(p.stem for p in (CONF / "tuned_set").glob("*.yaml"))]   # None: the preset's own
ALGOS = sorted(p.stem for p in (CONF / "algo").glob("*.yaml"))


def combinations() -> list[tuple[str, ...]]:
    """Each combination as its command-line overrides: every action with every preset (and its own
    tuned set), with each tuned set given explicitly (under the default preset and under none),
    and with each algo group."""
    out = []
    for action in ACTIONS:
        for exp in EXPERIMENTS:
            for tuned in TUNED_SETS if exp in (None, "~experiment") else [None]:
                ov = [f"action={action}"]
                ov += [] if exp is None else ["~experiment"] if exp == "~experiment" else [f"experiment={exp}"]
                out.append(tuple(ov + ([] if tuned is None else [f"tuned_set={tuned}"])))
        out += [(f"action={action}", f"algo={algo}") for algo in ALGOS if algo != "sac"]
    return out


def compose_all() -> dict[str, dict]:
    """{' '.join(overrides): the composed config (resolved, hydra left out)} of every combination."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
            return {" ".join(ov): OmegaConf.to_container(compose("config", overrides=list(ov)), resolve=True)
                    for ov in combinations()}
    finally:
        GlobalHydra.instance().clear()


@pytest.fixture(scope="module")
def composed():
    return compose_all()


def recorded() -> dict[str, dict]:
    """{overrides: config} of the record (each distinct config stored once)."""
    data = json.loads(RECORD.read_text())
    return {key: data["configs"][i] for key, i in data["combinations"].items()}


def record(path: Path) -> None:
    configs, index = [], {}
    for key, cfg in compose_all().items():
        text = json.dumps(cfg, sort_keys=True)
        index[key] = configs.index(text) if text in configs else configs.append(text) or len(configs) - 1
    lines = ",\n".join(json.dumps(json.loads(c), sort_keys=True, separators=(",", ":")) for c in configs)
    path.write_text(f'{{"combinations": {json.dumps(index, sort_keys=True, indent=1)},\n"configs": [\n{lines}]}}\n')


def test_every_combination_was_recorded(composed):
    assert set(composed) == set(recorded())


def test_each_composes_to_the_recorded_config_up_to_the_upgrade(composed):
    from parl.config import upgrade_config

    from parl.config_schema import implied_values
    from parl.training.resume import flat

    recorded_configs = recorded()
    for key, cfg in composed.items():
        old = OmegaConf.to_container(upgrade_config(OmegaConf.create(recorded_configs[key])), resolve=True)
        fo, fn = flat(old), flat(cfg)
        assert {k: fn.get(k, "<absent>") for k in fo} == fo, key   # every recorded value, unchanged
        # fields the record lacks are ones the dataclasses declare now (issue #49: the task's and the
        # logger's defaults are written out), each at the value those runs had
        implied = implied_values(old)
        added = {k: v for k, v in fn.items() if k not in fo}
        assert {k: implied.get(k, "<undeclared>") for k in added} == added, key


if __name__ == "__main__":
    if sys.argv[1:2] != ["--record"] or len(sys.argv) != 3:
        sys.exit("usage: python tests/test_composed_configs.py --record OUT.json")
    record(Path(sys.argv[2]))
