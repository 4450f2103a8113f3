"""The learner's share of the budget: warm-up decisions, gradient steps per batch, the fewest
decisions a budget gives, and the check that a run learns from at least one batch."""
from __future__ import annotations

from parl.agents.learner import algo_config
from parl.config_fields import ConfigError


def warmup_decisions(algo, budget_decisions: int | None = None) -> int:
    """Random-action decisions before learning. With algo.warmup_fraction set: that fraction of the
    run's decisions (`budget_decisions`, see min_decisions), never below one batch (algo.batch_size);
    otherwise the tuned warm-up times algo.warmup_scale."""
    algo = algo_config(algo)
    frac = algo.warmup_fraction
    if frac is not None:
        if budget_decisions is None:
            raise ValueError("algo.warmup_fraction is set: the warm-up needs the run's budget in decisions")
        return max(int(algo.batch_size), int(round(float(frac) * int(budget_decisions))))
    return int(round(float(algo.warmup_decisions) * float(algo.warmup_scale)))


def updates_per_batch(algo) -> int:
    """Gradient steps after each collected batch: algo.frames_per_batch x algo.utd_ratio, rounded."""
    algo = algo_config(algo)
    return int(round(int(algo.frames_per_batch) * float(algo.utd_ratio)))


def min_decisions(cfg, decision_steps: int) -> int:
    """The fewest policy decisions a run of this budget makes. In physics steps a decision lasts
    at most `decision_steps` (an episode can end inside one), so a budget B gives >= ceil(B / d)."""
    amount = int(cfg.budget.amount)
    return amount if cfg.budget.unit == "decisions" else -(-amount // int(decision_steps))


def _warmup_rule(a) -> str:
    if a.warmup_fraction is not None:
        return f"algo.warmup_fraction={a.warmup_fraction} of the run, >= algo.batch_size={a.batch_size}"
    return f"algo.warmup_decisions={a.warmup_decisions} x algo.warmup_scale={a.warmup_scale}"


def check_budget(cfg, a, iface) -> None:
    """ConfigError unless the run makes gradient steps and, after its warm-up, collects at least one
    batch (`cfg` the top level with its budget, `a` the learner's config, `iface` the interface)."""
    b = cfg.budget
    if updates_per_batch(a) < 1:
        raise ConfigError(f"algo.utd_ratio={a.utd_ratio} x algo.frames_per_batch={a.frames_per_batch} rounds to "
                          f"{updates_per_batch(a)} gradient steps per batch: no update would ever be made "
                          f"(need utd_ratio > {0.5 / int(a.frames_per_batch):g})")
    n = min_decisions(cfg, iface.decision_steps)
    warm = warmup_decisions(a, n)
    what = (f"budget.amount={b.amount} decisions" if b.unit == "decisions" else
            f"budget.amount={b.amount} physics steps (>= {n} {iface.name} decisions of "
            f"{iface.decision_steps} physics steps)")
    if n - warm < int(a.batch_size):
        raise ConfigError(f"{what} leaves {n - warm} decisions after the warm-up of {warm} decisions "
                          f"({_warmup_rule(a)}), "
                          f"fewer than one batch (algo.batch_size={a.batch_size}): the run would learn "
                          f"from less than one batch; raise the budget or lower the warm-up or batch size")
