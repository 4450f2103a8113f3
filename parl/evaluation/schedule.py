"""When a run evaluates, how often and what each evaluation costs: the one answer the training
loop, the run plan (parl.training.plan) and `parl-status` (parl.report.status) all read.

Progress is counted in budget.unit (decisions or 1 kHz physics steps). An evaluation is due at
the first batch boundary at or past each multiple of eval.every, and once more at the end of the
run when the budget is not a multiple of it; with eval.at_start, also before the first decision.
A batch never spans two multiples (parl.config refuses a batch longer than eval.every), so each
multiple reached before the last batch gives exactly one evaluation; the last batch's evaluation
also serves a multiple it spans.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class EvalSchedule:
    every: int               # eval.every, in budget.unit
    at_start: bool           # eval.at_start: one evaluation of the untrained policy
    amount: int              # budget.amount, in budget.unit
    episodes: int            # episodes per evaluation: grid positions x trials
    episode_max_steps: int   # physics steps of one episode that runs to its timeout

    @classmethod
    def of(cls, budget_amount: int, every: int, at_start: bool, grid_mm, trials: int,
           timeout_s: float) -> EvalSchedule:
        """The schedule of a run: its budget, its eval group's fields and its task's timeout (s)."""
        return cls(every=int(every), at_start=bool(at_start), amount=int(budget_amount),
                   episodes=len(list(grid_mm)) ** 2 * int(trials),
                   episode_max_steps=int(round(float(timeout_s) * 1000)))

    @classmethod
    def of_config(cls, cfg) -> EvalSchedule:
        """The schedule of a run config (composed, or read from a run dir's config.yaml)."""
        e = cfg.eval
        return cls.of(cfg.budget.amount, e.every, e.at_start, e.grid_mm, e.trials, cfg.env.task.timeout)

    # -- when -------------------------------------------------------------------------------------
    @property
    def first_due(self) -> int:
        """The progress at which the first evaluation after the start falls due."""
        return self.every

    def is_due(self, progress: int, next_due: int) -> bool:
        """True at a batch boundary where the loop evaluates: the next multiple reached, or the budget."""
        return progress >= next_due or progress >= self.amount

    def next_due(self, progress: int) -> int:
        """The first multiple of `every` past `progress`: when the next evaluation falls due."""
        return (int(progress) // self.every + 1) * self.every

    # -- how many ---------------------------------------------------------------------------------
    @property
    def count(self) -> int:
        """Evaluations of a whole run, at most: one fewer where the last batch reaches both the last
        multiple of `every` below the budget and the budget (one evaluation serves both)."""
        return int(self.at_start) + (self.amount - 1) // self.every + 1

    def held_by(self, progress: int, finished: bool) -> tuple[int, int]:
        """(fewest, most) evaluations a run has made once its last one was at `progress`: exact
        before the end; at the end `count`, or one fewer where the last batch spanned the last
        multiple below the budget (a budget that is no multiple of `every`)."""
        if not finished:
            n = int(self.at_start) + int(progress) // self.every
            return n, n
        below = (self.amount - 1) // self.every   # multiples of `every` below the budget
        merged = int(self.amount % self.every != 0 and below >= 1)
        return self.count - merged, self.count

    # -- what it costs ----------------------------------------------------------------------------
    @property
    def max_physics_steps(self) -> int:
        """Physics steps of one evaluation whose every episode runs to its timeout: the upper bound."""
        return self.episodes * self.episode_max_steps
