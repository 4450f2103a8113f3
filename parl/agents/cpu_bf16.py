"""Whether algo.matmul_precision=bf16 can pay on this CPU. bf16 autocast is faster than fp32 only
where the CPU multiplies bf16 natively (AVX512-BF16 or AMX-BF16: oneDNN's bf16 kernels); without
them every bf16 matmul is emulated. Measured: ~1.3x the fp32 update on the development machine
while it had native bf16 (docs/results/bench_2026-12-20), 0.07x the fp32 update
(figures.sac.*.train_bf16_over_train of `python -m parl_bench --quick`) and 0.02x for a bare
256x256 matmul on an AVX2-only CPU."""
from __future__ import annotations

from pathlib import Path

NATIVE_FLAGS = ("avx512_bf16", "amx_bf16")
AVX2_SLOWDOWN = "0.07x the fp32 update's speed measured on an AVX2-only CPU"


def cpu_flags(cpuinfo: str | None = None) -> set[str]:
    """The `flags` of /proc/cpuinfo (empty where there is none: not Linux)."""
    if cpuinfo is None:
        try:
            cpuinfo = Path("/proc/cpuinfo").read_text()
        except OSError:
            return set()
    for line in cpuinfo.splitlines():
        if line.startswith("flags"):
            return set(line.split(":", 1)[1].split())
    return set()


def has_native_bf16(flags: set[str] | None = None) -> bool | None:
    """True/False from the CPU flags; None where they cannot be read."""
    flags = cpu_flags() if flags is None else flags
    if not flags:
        return None
    return any(f in flags for f in NATIVE_FLAGS)


def bf16_warning(algo, device: str, flags: set[str] | None = None) -> str | None:
    """A warning for algo.matmul_precision=bf16 on a CPU learner (`device`) without native bf16; else None."""
    if algo.matmul_precision != "bf16":
        return None
    from parl.agents.learner import resolve_device
    if resolve_device(device).type != "cpu":
        return None
    native = has_native_bf16(flags)
    if native:
        return None
    why = ("this CPU has neither avx512_bf16 nor amx_bf16 (/proc/cpuinfo)" if native is False
           else "the CPU's flags could not be read (no /proc/cpuinfo)")
    return (f"parl: warning: algo.matmul_precision=bf16, but {why}: bf16 is emulated there and slower than "
            f"fp32 ({AVX2_SLOWDOWN}). Use algo.matmul_precision=fp32 (the default) on this machine.")
