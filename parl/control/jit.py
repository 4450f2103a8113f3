"""`njit` for the 100 Hz reference kernels: numba's when it is installed (simulation, training),
otherwise the plain Python function. The robot-side runtime (parl.deploy) needs only numpy and
torch; the kernels are written in the subset where both give the same IEEE arithmetic."""
from __future__ import annotations

try:
    from numba import njit
except ImportError:  # pragma: no cover - exercised by test_deploy in a subprocess that blocks numba
    def njit(*args, **kwargs):
        if len(args) == 1 and callable(args[0]) and not kwargs:
            return args[0]
        return lambda f: f

__all__ = ["njit"]
