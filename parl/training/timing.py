"""Timed blocks of the training loop. `train(cfg, run_dir, timer=LoopTimer())` measures where the
wall time goes (the bench does, benchmarks/training.py); without a timer the blocks cost a no-op
context manager each.

Blocks: collect (one batch from the Collector), rb_extend, rb_sample, update (one gradient
step), eval (the grid evaluation's rollouts), checkpoint (best.pt and checkpoint.pt writes).
Counts: eval_physics_steps (simulated steps of the evaluation episodes).
"""
from __future__ import annotations

import contextlib
import time
from collections import defaultdict


class NullTimer:
    def block(self, name: str):
        return contextlib.nullcontext()

    def count(self, name: str, amount: float) -> None:
        pass


class LoopTimer:
    """Seconds and calls per block, the start of each block's first call, and the (start, end)
    spans of the blocks named in `spans_of` (evaluations by default: few and long)."""

    def __init__(self, spans_of=("eval",)):
        self.seconds: dict[str, float] = defaultdict(float)
        self.calls: dict[str, int] = defaultdict(int)
        self.counts: dict[str, float] = defaultdict(float)
        self.first_start: dict[str, float] = {}
        self.spans: dict[str, list[tuple[float, float]]] = defaultdict(list)
        self._spans_of = frozenset(spans_of)

    @contextlib.contextmanager
    def block(self, name: str):
        t0 = time.perf_counter()
        self.first_start.setdefault(name, t0)
        try:
            yield
        finally:
            t1 = time.perf_counter()
            self.seconds[name] += t1 - t0
            self.calls[name] += 1
            if name in self._spans_of:
                self.spans[name].append((t0, t1))

    def count(self, name: str, amount: float) -> None:
        self.counts[name] += amount
