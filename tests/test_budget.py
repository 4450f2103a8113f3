"""Budget accounting (issue #14 part 1): budget.unit decisions | physics_steps, the evaluation
period in the same unit, gradient-step columns, and the validation of budgets that leave less
than one batch after the warm-up or utd ratios that give no update."""
from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from omegaconf import OmegaConf

from parl.config import ConfigError, upgrade_config, validate
from parl.paths import CONF_DIR

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def cfg_of():
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        yield lambda *ov: compose(config_name="config", overrides=list(ov))
    GlobalHydra.instance().clear()


def rows(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def run(cfg, d: Path) -> dict:
    from parl.training.loop import train
    validate(cfg)
    return train(cfg, d)


@pytest.mark.parametrize("unit,amount,every", [("decisions", 100, 40), ("physics_steps", 3000, 1000)])
def test_run_stops_within_one_batch_of_its_budget(cfg_of, tmp_path, unit, amount, every):
    cfg = cfg_of("action=tcp_vel", "experiment=smoke", f"budget.unit={unit}", f"budget.amount={amount}",
                 f"eval.every={every}", "eval.at_start=true")
    s = run(cfg, tmp_path)
    F, d = int(cfg.algo.frames_per_batch), 16          # 16 physics steps per tcp_vel decision
    done = s["decisions"] if unit == "decisions" else s["physics_steps"]
    batch = F if unit == "decisions" else F * d
    assert amount <= done < amount + batch
    assert s["finished"] and not s["interrupted"] and s["budget"] == {"unit": unit, "amount": amount}
    assert s["physics_steps"] == s["decisions"] * d     # a tcp_vel decision is never cut short
    ev, tr = rows(tmp_path / "eval.csv"), rows(tmp_path / "train.csv")
    # Evaluations at the start, at the first batch boundary past each multiple of eval.every, and
    # at the end, all counted in budget.unit.
    col = "decision_step" if unit == "decisions" else "physics_step"
    at = sorted({int(r[col]) for r in ev})
    assert at[0] == 0 and at[-1] == done
    for k, x in enumerate(at[1:-1], start=1):
        assert k * every <= x < k * every + batch
    assert len(at) == (done - 1) // every + 2 or len(at) == done // every + 1
    # Both counters and the gradient steps in both files; gradient steps as the summary says.
    for r in ev + tr:
        assert int(r["physics_step"]) == 16 * int(r["decision_step"])
    g = [int(r["gradient_step"]) for r in ev]
    assert g == sorted(g) and g[0] == 0 and g[-1] == s["updates"] > 0
    # Updates: one per decision, from the first batch boundary past the warm-up (1 decision).
    assert s["updates"] == s["decisions"]
    assert all(int(r["gradient_step"]) <= int(r["decision_step"]) for r in tr)


def test_apf_decision_budget_counts_decisions_not_physics(cfg_of, tmp_path):
    cfg = cfg_of("action=apf", "experiment=smoke", "budget.unit=decisions", "budget.amount=3", "eval.every=3")
    s = run(cfg, tmp_path)
    assert s["decisions"] == 3 and s["physics_steps"] <= 3 * 2000 and s["updates"] == 2


def test_budget_with_less_than_one_batch_after_warmup_is_rejected(cfg_of):
    # The former common_budget preset: 5e5 physics steps = 250 PA-RL decisions, 89 of them warm-up,
    # batch 256: it trained PA-RL with zero updates and said nothing.
    cfg = cfg_of("action=apf", "budget.unit=physics_steps", "budget.amount=500000", "algo.warmup_scale=0.1")
    with pytest.raises(ConfigError) as e:
        validate(cfg)
    msg = str(e.value)
    for part in ("budget.amount=500000 physics steps", ">= 250 apf decisions", "warm-up of 89 decisions",
                 "algo.batch_size=256", "161 decisions"):
        assert part in msg, (part, msg)
    cfg = cfg_of("action=tcp_vel", "experiment=paper", "budget.amount=30100")
    with pytest.raises(ConfigError, match=r"budget\.amount=30100 decisions leaves 100 decisions .*30000"):
        validate(cfg)
    validate(cfg_of("action=tcp_vel", "experiment=paper", "budget.amount=30256"))   # exactly one batch: allowed


def test_utd_ratio_without_updates_is_rejected_not_crashing(cfg_of, tmp_path):
    cfg = cfg_of("action=apf", "experiment=smoke", "algo.utd_ratio=0.4")
    with pytest.raises(ConfigError, match=r"algo\.utd_ratio=0\.4 x algo\.frames_per_batch=1 rounds to 0"):
        validate(cfg)
    # utd below 1 that still gives updates runs: 16 x 0.25 = 4 updates per batch.
    cfg = cfg_of("action=tcp_vel", "experiment=smoke", "algo.utd_ratio=0.25")
    s = run(cfg, tmp_path)
    assert s["updates"] == 4 * (s["decisions"] // 16)


def test_old_configs_are_read_in_the_new_fields():
    old = OmegaConf.load(ROOT / "docs/results/apf_full_budget/runs/apf_s0/config.yaml")
    assert "budget_physics_steps" in old
    new = upgrade_config(old)
    assert (new.budget.unit, new.budget.amount, new.eval.every) == ("physics_steps", 5_000_000, 1_000_000)
    assert "budget_physics_steps" not in new and "every_physics_steps" not in new.eval


def test_report_loads_committed_runs_without_gradient_step_column():
    from parl.report.load import load_run
    r = load_run(ROOT / "docs/results/apf_full_budget/runs/apf_s0")
    assert "gradient_step" not in r.eval and r.eval["physics_step"].size
    assert (r.budget, r.budget_unit, r.budget_label) == (5_000_000, "physics_steps", "5,000,000 physics steps")
    s = json.loads((ROOT / "docs/results/apf_full_budget/runs/apf_s0/summary.json").read_text())
    assert s["physics_steps"] >= r.budget


def test_progress_bar_shows_the_unit_and_an_eta(cfg_of, tmp_path, capsys):
    cfg = cfg_of("action=tcp_vel", "experiment=smoke", "budget.unit=decisions", "budget.amount=64",
                 "eval.every=64", "progress=true")
    run(cfg, tmp_path)
    err = capsys.readouterr().err
    last = err.replace("\r", "\n").strip().splitlines()[-1]
    import re
    assert "tcp_vel s0" in last and re.search(r"64(\.0)?/64(\.0)?", last) and "decisions/s" in last, last
    assert "<" in last and "dec=64" in last and "phys=1024" in last, last   # tqdm's elapsed<remaining


def test_the_bar_counts_the_episodes_of_an_evaluation(cfg_of, tmp_path, capsys, monkeypatch):
    """An evaluation (a minute for 27 episodes, at the run's start too) moves the bar episode by
    episode on a terminal, so it never looks hung; off one the throttled bar stays quiet."""
    from parl.training import console
    cfg = cfg_of("action=tcp_vel", "experiment=smoke", "budget.unit=decisions", "budget.amount=64",
                 "eval.every=32", "eval.trials=2", "progress=true")
    monkeypatch.setattr(console, "is_terminal", lambda stream: True)
    run(cfg, tmp_path / "tty")
    err = capsys.readouterr().err
    assert "evaluating: episode 1/2" in err and "evaluating: episode 2/2" in err, err[-2000:]
    monkeypatch.setattr(console, "is_terminal", lambda stream: False)
    run(cfg, tmp_path / "log")
    assert "evaluating: episode 1/2" not in capsys.readouterr().err


def test_warmup_fraction_is_one_rule_for_every_method_floored_at_one_batch(cfg_of):
    from parl.config import min_decisions, warmup_decisions
    cases = {"apf": 2000, "tcp_vel": 16}
    for name, steps in cases.items():
        cfg = cfg_of(f"action={name}", "budget.unit=decisions", "budget.amount=10000", "algo.warmup_fraction=0.1")
        validate(cfg)
        assert warmup_decisions(cfg.algo, min_decisions(cfg, steps)) == 1000, name
        # a short run: 10 % of 2,000 is under one batch of 256, so the floor applies
        short = cfg_of(f"action={name}", "budget.unit=decisions", "budget.amount=2000", "algo.warmup_fraction=0.1")
        assert warmup_decisions(short.algo, 2000) == 256
        # in physics steps, the fraction is of the fewest decisions the run makes
        ps = cfg_of(f"action={name}", "budget.unit=physics_steps", "budget.amount=8000000", "algo.warmup_fraction=0.1")
        assert warmup_decisions(ps.algo, min_decisions(ps, steps)) == max(256, round(0.1 * 8000000 / steps))
    # null keeps the tuned warm-up; a fraction outside [0, 1) is refused naming the field
    assert warmup_decisions(cfg_of("action=tcp_vel", "experiment=paper").algo) == 30000
    with pytest.raises(ConfigError, match=r"algo\.warmup_fraction=1\.5: allowed"):
        validate(cfg_of("action=tcp_vel", "algo.warmup_fraction=1.5"))
    with pytest.raises(ValueError, match="warmup_fraction"):
        warmup_decisions(cfg_of("action=tcp_vel", "algo.warmup_fraction=0.1").algo)
