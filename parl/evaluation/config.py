"""The `eval` group: the fixed-grid evaluation protocol (paper, Sec. Experiments): the task's
offsets on a grid, trials per position, the deterministic policy, estimation error and noise
resampled per episode from fixed seeds shared by every method. Its one source of defaults, ranges
and docs."""
from __future__ import annotations

from dataclasses import dataclass
from typing import List

from parl.config_fields import AT_LEAST_1, SEED, ConfigError, Range, setting


@dataclass
class EvalConfig:
    grid_mm: List[float] = setting([-50.0, 0.0, 50.0], "the task's offsets per axis, mm (the 3x3 grid)",
                                   Range(-1000.0, 1000.0))
    trials: int = setting(3, "episodes per grid position (27 in all)", AT_LEAST_1)
    every: int = setting(250_000, "evaluate (and checkpoint) every this many training steps, counted in budget.unit",
                         AT_LEAST_1)
    at_start: bool = setting(False, "also evaluate the untrained policy at step 0")
    seed: int = setting(12345, "base seed of evaluation episodes (episode k uses seed + k)", SEED)
    # 1 kHz physics: a trajectory is never saved finer than every physics step
    save_trajectory_hz: float = setting(100, "rate saved evaluation trajectories are decimated to (metrics use 1 kHz)",
                                        Range(0.0, 1000.0, lo_open=True))

    metrics: List[str] = setting([], "metrics beyond the built-in ones: a registered name, or the dotted path "
                                 "package.module.NAME of a parl.evaluation.registry.Metric outside parl")

    def validate(self) -> None:
        if len(self.grid_mm) == 0:
            raise ConfigError("eval.grid_mm=[]: the evaluation grid needs at least one position")
