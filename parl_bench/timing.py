"""Timing primitives: every rate comes with the wall and CPU time it was measured over, and
every comparison is made between blocks interleaved in the same run (A B A B ..., order rotated
each round), so that load from other processes on the machine hits both sides alike."""
from __future__ import annotations

import statistics
import time
from dataclasses import dataclass, field
from typing import Callable


@dataclass
class Sample:
    """One timed block: wall seconds, CPU seconds of the calling thread, and the work done."""

    wall: float
    cpu: float
    units: dict[str, float] = field(default_factory=dict)


class Clock:
    """`with Clock() as c: ...` then c.wall, c.cpu (thread CPU time: excludes time the OS gave
    other processes, so it moves less with machine load than wall time)."""

    def __enter__(self):
        self._c0 = time.thread_time()
        self._w0 = time.perf_counter()
        return self

    def __exit__(self, *exc):
        self.wall = time.perf_counter() - self._w0
        self.cpu = time.thread_time() - self._c0
        return False

    def sample(self, **units: float) -> Sample:
        return Sample(self.wall, self.cpu, dict(units))


def interleave(cases: dict[str, Callable[[], Sample]], rounds: int, warmup: int = 1) -> dict[str, list[Sample]]:
    """Run every case once per round, the order rotated each round; `warmup` untimed rounds first
    (numba/JIT caches, allocator, branch predictors)."""
    names = list(cases)
    for _ in range(warmup):
        for n in names:
            cases[n]()
    out: dict[str, list[Sample]] = {n: [] for n in names}
    for r in range(rounds):
        k = r % len(names)
        for n in names[k:] + names[:k]:
            out[n].append(cases[n]())
    return out


def rate(samples: list[Sample], unit: str, clock: str = "wall") -> float:
    """Work per second over all blocks (sum of work / sum of time)."""
    t = sum(getattr(s, clock) for s in samples)
    return sum(s.units[unit] for s in samples) / t


def round_ratios(num: list[Sample], den: list[Sample], unit: str, clock: str = "wall") -> list[float]:
    """rate(num) / rate(den) of each round's back-to-back pair."""
    return [(a.units[unit] / getattr(a, clock)) / (b.units[unit] / getattr(b, clock)) for a, b in zip(num, den)]


def ratio(num: list[Sample], den: list[Sample], unit: str, clock: str = "wall") -> float:
    """Median over rounds of rate(num) / rate(den): each round's pair ran back to back, so a load
    change between rounds cancels; the median drops rounds where it changed inside a pair."""
    return statistics.median(round_ratios(num, den, unit, clock))


def iqr(values: list[float]) -> tuple[float, float]:
    """Interquartile range (min and max below 4 values)."""
    if len(values) < 4:
        return min(values), max(values)
    q = statistics.quantiles(values, n=4)
    return q[0], q[2]


def spread(num: list[Sample], den: list[Sample], unit: str, clock: str = "wall") -> tuple[float, float]:
    """Interquartile range of the per-round ratios (how much the load moved them)."""
    return iqr(round_ratios(num, den, unit, clock))
