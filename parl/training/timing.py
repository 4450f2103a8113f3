"""Timed blocks of the training loop. `train()` always times them (a LoopTimer costs ~1 us per block,
against milliseconds per update) and writes their totals over all sessions of the run into
summary.json's "time_s"; the bench passes its own LoopTimer to read spans too (parl_bench/training.py).

Blocks: collect (one batch from the Collector), rb_extend, rb_sample, update (one gradient
step), eval (the grid evaluation's rollouts), checkpoint (best.pt and checkpoint.pt writes).
Counts: eval_physics_steps (simulated steps of the evaluation episodes).
"""
from __future__ import annotations

import contextlib
import time
from collections import defaultdict


# Why not torchrl's timeit (torchrl._utils.timeit, TorchRL 0.14.1, checked in its source, issue #17):
# its registry (class attribute _REG, one per process) keeps per name only [mean s/call, total s,
# calls]; todict(percall=False) gives the totals, the call count only the private _REG. erase()
# zeroes it between runs (names stay, at 0.0), so sequential runs' totals would work. What it does
# not have: the start of a block is kept on the timeit instance and never recorded (mark_start /
# mark_end pop it), so neither first_start["update"] nor the eval spans exist, and the bench's
# steady-state rate (first gradient step to the end, evaluations after it taken out) and warmup_s
# cannot be computed; no counters (eval_physics_steps); wall time from time.time(), not
# perf_counter. The bench's other timer, parl_bench.timing.Clock, also needs thread CPU time and
# one sample per interleaved round, which a per-name mean/total cannot give.
class LoopTimer:
    """Seconds and calls per block, the start of each block's first call, the end of the latest
    block (`last_end`: with first_start, what lies before and after the loop, i.e. a run's one-off
    setup and teardown), and the (start, end) spans of the blocks named in `spans_of` (evaluations
    by default: few and long)."""

    def __init__(self, spans_of=("eval",)):
        self.seconds: dict[str, float] = defaultdict(float)
        self.calls: dict[str, int] = defaultdict(int)
        self.counts: dict[str, float] = defaultdict(float)
        self.first_start: dict[str, float] = {}
        self.spans: dict[str, list[tuple[float, float]]] = defaultdict(list)
        self.last_end: float | None = None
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
            self.last_end = t1
            if name in self._spans_of:
                self.spans[name].append((t0, t1))

    def count(self, name: str, amount: float) -> None:
        self.counts[name] += amount
