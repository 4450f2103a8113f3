"""Every run config committed under docs/results still loads into today's typed config (issue
#49: the upgrade path): each group into its dataclass, the env's parts, the schedule, and the
fields an older config lacks take the values its run had (setting's legacy), never today's
defaults. Cross-field rules that only refuse to *start* a run (the budget leaving less than one
batch after the warm-up, a rule added after docs/results/common_budget's runs) are not asked."""
from __future__ import annotations

from pathlib import Path

from omegaconf import OmegaConf

from parl.agents.learner import algo_config
from parl.config import env_kwargs, upgrade_config
from parl.config_fields import build_dataclass
from parl.config_schema import TopConfig, top_fields
from parl.evaluation.config import EvalConfig
from parl.evaluation.schedule import EvalSchedule

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = sorted((ROOT / "docs" / "results").rglob("config.yaml"))


def test_every_committed_run_config_loads_with_the_values_its_run_had():
    assert len(CONFIGS) > 100
    lacked = {"success_value": 0, "critic_layer_norm": 0}
    for f in CONFIGS:
        raw = OmegaConf.load(f)
        cfg = upgrade_config(OmegaConf.load(f))
        top = build_dataclass("", TopConfig, top_fields(cfg))
        algo = algo_config(cfg.algo)
        build_dataclass("eval", EvalConfig, cfg.eval)
        kw = env_kwargs(cfg)
        assert EvalSchedule.of_config(cfg).count >= 1 and top.seed == raw.seed, f
        for field, legacy in (("success_value", "terminal"), ("critic_layer_norm", False)):
            if field not in raw.algo:
                lacked[field] += 1
                assert getattr(algo, field) == legacy, (f, field)
            else:
                assert getattr(algo, field) == raw.algo[field], (f, field)
        if "velocity" not in raw.env.obs_scale:   # divided by its v_max, as its run did
            assert kw["obs_scale"].velocity_scale(kw["bounds"].v_max) == raw.env.bounds.v_max, f
    assert lacked["success_value"] > 0   # the legacy path is exercised by the committed records
