"""algo.matmul_precision=bf16 warns where the CPU has no native bf16 (parl.agents.cpu_bf16)."""
from __future__ import annotations

from parl.agents.cpu_bf16 import bf16_warning, cpu_flags, has_native_bf16
from parl.config import compose, run_config

AVX2 = "processor\t: 0\nflags\t\t: fpu sse2 avx avx2 fma\n"
SPR = "processor\t: 0\nflags\t\t: fpu avx2 avx512f avx512_bf16 amx_bf16 amx_tile\n"


def test_flags_are_read_from_cpuinfo():
    assert cpu_flags(AVX2) == {"fpu", "sse2", "avx", "avx2", "fma"}
    assert has_native_bf16(cpu_flags(AVX2)) is False
    assert has_native_bf16(cpu_flags(SPR)) is True
    assert has_native_bf16(set()) is None


def test_bf16_on_an_avx2_cpu_warns_with_the_slowdown_and_fp32_does_not():
    bf16 = run_config(compose(["experiment=smoke", "algo.matmul_precision=bf16"])).algo
    w = bf16_warning(bf16, "cpu", cpu_flags(AVX2))
    assert w is not None and "avx512_bf16" in w and "0.07x" in w and "algo.matmul_precision=fp32" in w
    assert bf16_warning(bf16, "cpu", cpu_flags(SPR)) is None
    assert bf16_warning(run_config(compose(["experiment=smoke"])).algo, "cpu", cpu_flags(AVX2)) is None
    assert "could not be read" in bf16_warning(bf16, "cpu", set())
