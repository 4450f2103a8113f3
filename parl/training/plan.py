"""What a run will do, said once at its start, and how long it will take.

`describe` prints the plan before the first decision: method, budget in both units (decisions and
1 kHz physics steps), warm-up and gradient steps, the evaluation protocol, and a wall clock
projected from per-unit costs measured on the development machine (COSTS); above WARN_HOURS it
warns and names the presets that finish in minutes. `Pace` replaces the table's guess with this
run's own rates: once the run has made PACE_AFTER_S seconds of gradient steps it prints one line
with the measured cost per decision, per evaluation and the projected total. Both only read
clocks and counters: nothing a run computes depends on them.
"""
from __future__ import annotations

import os
import time
from dataclasses import dataclass

from parl.config import min_decisions, typed, updates_per_batch, warmup_decisions

# Seconds per unit of work, one free core of the 2-core development machine, fp32, 2x256 networks
# with LayerNorm critics, batch 256 (the bench of docs/results/bench_2026-12-20,
# bench_20261220-201359.json: e2e.apf collection 34.4k physics steps/s, e2e.tcp_vel collection
# 10.8k physics steps/s = 1.49 ms per 16-step decision, update_rate_in_loop 51-54 /s, evaluation
# 65k physics steps/s, e2e.tcp_vel.eval_decision_in_contact_s 1.55 ms). A collected decision costs
# COLLECT_DECISION_S + its physics steps x COLLECT_PHYSICS_STEP_S (the two e2e rates solved for
# both); an evaluation decision likewise.
@dataclass(frozen=True)
class Costs:
    collect_decision_s: float = 1.0e-3
    collect_physics_step_s: float = 28.5e-6
    update_s: float = 1.0 / 52.0
    eval_decision_s: float = 1.3e-3
    eval_physics_step_s: float = 15.0e-6


COSTS = Costs()
WARN_HOURS = 3.0
PACE_AFTER_S = 30.0   # seconds of gradient steps before the measured pace is printed
METHODS = {"apf": "PA-RL (potential-field action)", "tcp_vel": "TCP-Vel", "tcp_pose": "TCP-Pose",
           "vices": "VICES (variable impedance)"}
PRESETS_HINT = ("experiment=quick (the default: PA-RL ~5-12 min, a baseline ~25-45 min), experiment=smoke "
                "(seconds), experiment=equal_decisions (10^4 decisions per run, ~4-20 min); experiment=paper and "
                "experiment=equal_time are the full-scale protocols")


def human(seconds: float) -> str:
    """`42 s`, `12 min`, `3.4 h`, `5.2 days`."""
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    if seconds < 3 * 86400:
        return f"{seconds / 3600:.1f} h"
    return f"{seconds / 86400:.1f} days"


@dataclass(frozen=True)
class Plan:
    method: str
    unit: str
    amount: int
    decisions: int          # the fewest the budget makes (in physics steps an episode can end inside one)
    physics_steps: int      # the most the budget makes
    decision_steps: int
    warmup: int
    updates: int
    evaluations: int
    eval_every: int
    at_start: bool
    eval_episodes: int
    episode_max_steps: int

    @property
    def eval_max_physics_steps(self) -> int:
        return self.eval_episodes * self.episode_max_steps

    def training_s(self, c: Costs = COSTS) -> float:
        return (self.decisions * c.collect_decision_s + self.physics_steps * c.collect_physics_step_s
                + self.updates * c.update_s)

    def evaluation_s(self, c: Costs = COSTS) -> float:
        """One evaluation with every episode running to its timeout: the upper bound."""
        steps = self.eval_max_physics_steps
        return steps * c.eval_physics_step_s + steps / self.decision_steps * c.eval_decision_s

    def total_s(self, c: Costs = COSTS) -> float:
        return self.training_s(c) + self.evaluations * self.evaluation_s(c)


def plan_of(cfg, interface) -> Plan:
    """The plan of a run config (its RunConfig, or a composed config, validated here)."""
    rc = typed(cfg)
    d = int(interface.decision_steps)
    unit, amount = rc.budget.unit, rc.budget.amount
    schedule = rc.schedule
    n = min_decisions(rc, d)
    warm = min(warmup_decisions(rc.algo, n), n)
    upd = updates_per_batch(rc.algo)
    per_decision = upd / rc.algo.frames_per_batch
    return Plan(method=interface.name, unit=unit, amount=amount, decisions=n,
                physics_steps=amount if unit == "physics_steps" else amount * d, decision_steps=d,
                warmup=warm, updates=int(round(max(0, n - warm) * per_decision)),
                evaluations=schedule.count, eval_every=schedule.every, at_start=schedule.at_start,
                eval_episodes=schedule.episodes, episode_max_steps=schedule.episode_max_steps)


def _n(x: int) -> str:
    return f"{x:,}"


def _count(x: int, noun: str) -> str:
    return f"{x:,} {noun}" + ("" if x == 1 else "s")


def machine_load() -> tuple[float, int]:
    """(1-minute load average, cores) of this machine; (0, cores) where the OS gives no load."""
    cores = os.cpu_count() or 1
    try:
        return float(os.getloadavg()[0]), cores
    except (OSError, AttributeError):
        return 0.0, cores


def load_factor(load: float, cores: int) -> float:
    """How much longer than on a free core a one-thread run takes here now: with `load` runnable
    processes on `cores` cores, this run (one more) gets cores / (load + 1) of a core, at most one."""
    return max(1.0, (float(load) + 1.0) / max(1, int(cores)))


def describe(p: Plan, seed: int, resumed_at: int = 0, load: tuple[float, int] | None = None) -> str:
    """The start-of-run block (several lines, no trailing newline). load: (load average, cores)
    the projection is scaled for (default: this machine's now, machine_load)."""
    unit = p.unit.replace("_", " ")
    if p.unit == "decisions":
        budget = (f"{_n(p.amount)} decisions = up to {_n(p.physics_steps)} physics steps "
                  f"({_n(p.decision_steps)} per decision, 1 kHz)")
    else:
        budget = (f"{_n(p.amount)} physics steps ({p.amount / 1000:,.0f} s simulated) = at least {_n(p.decisions)} "
                  f"decisions of {_n(p.decision_steps)} physics steps")
    when = ("at the start and " if p.at_start else "") + f"every {_n(p.eval_every)} {unit}"
    la, cores = machine_load() if load is None else load
    k = load_factor(la, cores)
    total = p.total_s() * k
    lines = [
        "parl: run plan",
        f"  method      {METHODS.get(p.method, p.method)} [action={p.method}], seed {seed}",
        f"  budget      {budget}",
        f"  learning    {_count(p.warmup, 'random warm-up decision')}, then ~{_count(p.updates, 'gradient step')}",
        f"  evaluation  {when}: {_count(p.evaluations, 'evaluation')} of {_count(p.eval_episodes, 'episode')} "
        f"(each up to {p.episode_max_steps / 1000:g} s simulated)",
        f"  projected   ~{human(total)} (training ~{human(p.training_s() * k)}, evaluations <= "
        f"~{human(p.evaluations * p.evaluation_s() * k)})"
        + (f" with this machine's load now ({la:.1f} on {cores} cores: x{k:.1f} the ~{human(p.total_s())} of a free core)"
           if k > 1.0 else " at one free core's rates on the development machine"),
        "              (a slower CPU or more load takes longer; this run's own pace follows once it learns)",
    ]
    if resumed_at:
        lines.append(f"  resumed     at {_n(resumed_at)} {unit}: the projection is for the whole run")
    if total > WARN_HOURS * 3600:
        lines.append(f"parl: warning: this run is projected at ~{human(total)}, more than {WARN_HOURS:g} h. "
                     f"Shorter presets: {PRESETS_HINT}.")
    return "\n".join(lines)


class Pace:
    """One line, once, with this run's measured rates: after PACE_AFTER_S seconds of gradient steps,
    the seconds per collected decision (collection, buffer and updates: the wall clock outside
    evaluations, over the decisions since the first gradient step), the seconds per evaluation
    (evaluations done so far, or the plan's bound) and the projected total and remaining time."""

    def __init__(self, plan: Plan):
        self.plan = plan
        self.start = None   # (wall clock, decisions, eval seconds) at the first gradient step seen
        self.done = False

    def observe(self, st, timer) -> str | None:
        """The line to print, the first time the pace is known; None otherwise."""
        if self.done or st.updates == 0:
            return None
        now, eval_s = time.perf_counter(), float(timer.seconds.get("eval", 0.0))
        if self.start is None:
            self.start = (now, st.decisions, eval_s)
            return None
        t0, d0, e0 = self.start
        span = (now - t0) - (eval_s - e0)
        if span < PACE_AFTER_S or st.decisions <= d0:
            return None
        self.done = True
        p = self.plan
        per_decision = span / (st.decisions - d0)
        evals = int(timer.calls.get("eval", 0))
        per_eval = eval_s / evals if evals else p.evaluation_s()
        left_decisions = max(0, p.decisions - st.decisions)
        left_evals = max(0, p.evaluations - st.evals_done)
        left = left_decisions * per_decision + left_evals * per_eval
        line = (f"parl: measured pace: {per_decision * 1000:.1f} ms per learning decision, "
                f"{human(per_eval)} per evaluation{'' if evals else ' (the plan bound: none measured yet)'}; "
                f"~{human(left)} left ({_n(left_decisions)} decisions, {left_evals} evaluations)")
        if left > WARN_HOURS * 3600:
            line += f"\nparl: warning: more than {WARN_HOURS:g} h left. Shorter presets: {PRESETS_HINT}."
        return line
