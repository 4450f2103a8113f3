"""The run plan printed at the start of every run (parl.training.plan): budget in both units,
evaluations, projected wall clock, the warning above a few hours, and the measured-pace line."""
from __future__ import annotations

import types

import pytest

from parl.config import compose, interface_kwargs
from parl.interfaces import get_interface
from parl.training import plan as plan_mod
from parl.training.plan import Costs, Pace, describe, human, plan_of


def _plan(*overrides):
    cfg = compose(list(overrides))
    name, kw = interface_kwargs(cfg)
    return plan_of(cfg, get_interface(name, **kw))


def test_the_default_run_is_quick_and_its_plan_counts_both_units():
    p = _plan()   # no preset: experiment=quick, PA-RL
    assert (p.method, p.unit, p.amount, p.decisions, p.physics_steps) == ("apf", "decisions", 3000, 3000, 6_000_000)
    assert (p.warmup, p.updates, p.evaluations, p.eval_episodes) == (888, 2112, 7, 27)
    text = describe(p, seed=0)
    assert "3,000 decisions = up to 6,000,000 physics steps" in text and "7 evaluations of 27 episodes" in text
    assert "at the start and every 500 decisions" in text and "warning" not in text
    assert p.total_s() < 3600   # minutes, not hours


def test_a_baseline_budget_in_physics_steps_gives_its_fewest_decisions():
    p = _plan("action=tcp_vel")   # quick for a baseline: 1.5e6 physics steps
    assert (p.unit, p.amount, p.decisions, p.warmup, p.updates) == ("physics_steps", 1_500_000, 93_750, 30_000, 63_750)
    assert "at least 93,750 decisions of 16 physics steps" in describe(p, seed=3)


def test_paper_scale_warns_and_names_the_presets():
    text = describe(_plan("experiment=paper"), seed=0)
    assert "days" in text
    warning = [ln for ln in text.splitlines() if "warning" in ln]
    assert len(warning) == 1 and "experiment=quick" in warning[0] and "experiment=smoke" in warning[0]


def test_projection_is_the_sum_of_its_unit_costs():
    p = _plan("experiment=equal_decisions", "action=tcp_pose")
    ones = Costs(1.0, 0.0, 0.0, 0.0, 0.0)
    assert p.total_s(ones) == p.decisions
    upd = Costs(0.0, 0.0, 1.0, 0.0, 0.0)
    assert p.total_s(upd) == p.updates == 9000
    ev = Costs(0.0, 0.0, 0.0, 0.0, 1.0)
    assert p.total_s(ev) == p.evaluations * 27 * 20_000


def test_human_durations():
    assert [human(s) for s in (5, 600, 7200, 5 * 86400)] == ["5 s", "10 min", "2.0 h", "5.0 days"]


def test_pace_prints_once_after_enough_learning(monkeypatch):
    p = _plan()
    clock = [100.0]
    monkeypatch.setattr(plan_mod.time, "perf_counter", lambda: clock[0])
    st = types.SimpleNamespace(updates=0, decisions=888, evals_done=1)
    timer = types.SimpleNamespace(seconds={"eval": 20.0}, calls={"eval": 1})
    pace = Pace(p)
    assert pace.observe(st, timer) is None            # warm-up: no gradient step yet
    st.updates, st.decisions = 1, 889
    assert pace.observe(st, timer) is None            # the first gradient step starts the window
    clock[0], st.decisions = 110.0, 989
    assert pace.observe(st, timer) is None            # 10 s < PACE_AFTER_S
    clock[0], st.decisions, timer.seconds["eval"], timer.calls["eval"] = 160.0, 1389, 30.0, 2   # 60 s, 10 evaluating
    line = pace.observe(st, timer)
    # 50 s over 500 decisions: 100 ms each; 2 evaluations in 30 s; 1,611 decisions and 6 evaluations left
    assert line is not None and "100.0 ms per learning decision" in line and "15 s per evaluation" in line
    assert f"~{human(1611 * 0.1 + 6 * 15.0)} left" in line
    clock[0] = 500.0
    assert pace.observe(st, timer) is None            # once only


@pytest.mark.parametrize("preset", ["smoke", "quick", "equal_time", "equal_decisions", "paper", "confirmatory"])
def test_every_preset_has_a_plan(preset):
    assert "parl: run plan" in describe(_plan(f"experiment={preset}"), seed=0)


def test_the_projection_counts_the_machines_load():
    """A one-thread run among `load` others on `cores` cores gets cores / (load + 1) of a core: the
    plan scales its projection by that and says so; a free machine gets the free-core figure."""
    from parl.training.plan import load_factor
    p = _plan()
    free = describe(p, seed=0, load=(0.3, 2))
    busy = describe(p, seed=0, load=(4.0, 2))
    assert load_factor(0.3, 2) == 1.0 and load_factor(4.0, 2) == 2.5 and load_factor(1.0, 2) == 1.0
    assert "at one free core's rates" in free and f"~{human(p.total_s())} (training" in free
    assert f"~{human(2.5 * p.total_s())} (training" in busy
    assert f"with this machine's load now (4.0 on 2 cores: x2.5 the ~{human(p.total_s())} of a free core)" in busy
