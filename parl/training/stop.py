"""Stop requests by signal: SIGINT/SIGTERM/SIGUSR2 (what Slurm/submitit send before preemption or
timeout) set a flag; the loop checkpoints at the next batch boundary and returns."""
from __future__ import annotations

import signal

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGUSR2)


class StopRequested:
    """The handlers in place before (e.g. submitit's requeue handler) are restored on exit;
    parl.main then passes a SIGTERM/SIGUSR2 on to them."""

    def __init__(self):
        self.flag = False
        self.signum = None
        self._old = {}

    def __enter__(self):
        for s in STOP_SIGNALS:
            self._old[s] = signal.signal(s, self._handle)
        return self

    def _handle(self, signum, frame):
        if self.flag and signum == signal.SIGINT:  # second Ctrl-C: give up immediately
            raise KeyboardInterrupt
        if not self.flag:
            self.flag, self.signum = True, signum

    def __exit__(self, *exc):
        for s, h in self._old.items():
            signal.signal(s, h)

    @property
    def signal_name(self) -> str | None:
        return signal.Signals(self.signum).name if self.signum is not None else None
