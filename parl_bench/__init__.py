"""Performance bench: `python -m parl_bench [--quick] [--out outputs/bench] [--only SECTIONS] [--profile]`.

Measures, in one run, (1) raw mj_step/s of the scene in contact and in free space, (2) the 1 kHz
controlled loop (PegInHoleSim.advance) against it on the same state, (3) decision steps/s of
every interface from the bare simulation up to the TorchRL env, (4) SAC updates/s of the training
update (FastSACLoss) and of TorchRL's stock SACLoss against a plain-PyTorch reference, (5) end-to-end training throughput of apf and tcp_vel
with the wall time split into collection / update / evaluation, (6) peak RSS of training runs
in child processes, (7) the throughput of a 2-job joblib multirun against one job. Prints a table (with informational targets: met, below or above target) and writes
<out>/bench_<timestamp>.json and <out>/latest.json.

Machine load: comparisons are ratios of blocks interleaved within the run (see timing.py), and
CPU-time rates are reported next to wall-clock ones. torch runs with one intra-op thread.
`--profile` instead writes cProfile reports (tcp_vel env.step loop, sac_update, the collector,
the evaluation rollout) and a per-call breakdown of the 1 kHz loop.
"""
from __future__ import annotations

import argparse
import datetime as _dt
import os
import sys
import time
from pathlib import Path

from parl.provenance import versions

SECTIONS = ("physics", "env", "sac", "e2e", "rss", "multirun")
# with --only: the tcp_vel e2e run on algo=sac_torchrl (the stock SACLoss path) / on
# algo.matmul_precision=bf16 (parl_bench.training.E2E_VARIANTS)
OPTIONAL = ("e2e_torchrl", "e2e_bf16")


def paper_protocol() -> dict:
    """Evaluation count and episodes per evaluation of the 5e6-physics-step APF protocol the
    projection is made for (experiment=equal_time: the paper's evaluation protocol, budget in
    physics steps; experiment=paper counts 5e6 decisions, 10^10 physics steps for APF)."""
    from parl.config import compose
    cfg = compose(["action=apf", "experiment=equal_time"])
    e = cfg.eval
    evals = int(cfg.budget.amount) // int(e.every) + (1 if e.at_start else 0)
    return {"evals": evals, "episodes_per_eval": len(e.grid_mm) ** 2 * int(e.trials),
            "budget_amount": int(cfg.budget.amount), "budget_unit": str(cfg.budget.unit)}


def baseline_protocol() -> dict:
    """Counts of a full equal-time baseline run (tcp_vel, experiment=equal_time): decisions, warm-up,
    evaluations, episodes per evaluation, and the timeout in decisions (longest episode)."""
    from parl.config import compose
    from parl.config import warmup_decisions
    cfg = compose(["action=tcp_vel", "experiment=equal_time"])
    assert cfg.budget.unit == "physics_steps", cfg.budget.unit   # equal_time counts simulated time
    e = cfg.eval
    steps = int(round(float(cfg.action.decision_period) * 1000))
    evals = int(cfg.budget.amount) // int(e.every) + (1 if e.at_start else 0)
    return {"decisions": int(cfg.budget.amount) // steps, "decision_steps": steps,
            "warmup_decisions": warmup_decisions(cfg.algo), "evals": evals,
            "episodes_per_eval": len(e.grid_mm) ** 2 * int(e.trials),
            "episode_decisions_max": int(round(float(cfg.env.task.timeout) / float(cfg.action.decision_period)))}


def cpu_meta() -> dict:
    """What the bf16 figures depend on: torch's CPU capability and whether the CPU has native bf16
    (parl.agents.cpu_bf16: avx512_bf16 or amx_bf16 in /proc/cpuinfo; None where unreadable)."""
    import torch

    from parl.agents.cpu_bf16 import cpu_flags, has_native_bf16
    flags = cpu_flags()
    return {"torch_capability": torch.backends.cpu.get_cpu_capability(), "native_bf16": has_native_bf16(flags),
            "bf16_flags": sorted(f for f in flags if "bf16" in f or f.startswith("amx"))}


def run(quick: bool, out: Path, sections=SECTIONS) -> dict:
    import torch
    threads_default = torch.get_num_threads()
    torch.set_num_threads(1)
    t_start = time.perf_counter()
    vers = versions()   # one git lookup for both fields
    meta = {"timestamp": _dt.datetime.now().strftime("%Y%m%d-%H%M%S"), "quick": quick, "argv": sys.argv,
            "sections": list(sections), "cpu_count": os.cpu_count(), "loadavg_start": list(os.getloadavg()),
            "torch_num_threads": torch.get_num_threads(), "torch_num_threads_default": threads_default,
            "git_commit": vers["parl_git_commit"], "versions": vers, "cpu": cpu_meta()}
    figs: dict[str, float] = {}
    ctx: dict = {}

    def section(name, fn):
        t0 = time.perf_counter()
        print(f"bench: {name} ...", file=sys.stderr, flush=True)
        f, c = fn()
        figs.update(f)
        ctx[name] = c
        ctx.setdefault("section_seconds", {})[name] = round(time.perf_counter() - t0, 2)

    from parl_bench import envs, physics, sac, training
    if "physics" in sections:
        section("physics", lambda: physics.run(quick))
    if "env" in sections:
        section("env", lambda: envs.run(quick))
    if "sac" in sections:
        section("sac", lambda: sac.run(quick))
    if "e2e" in sections:
        def e2e():
            f1, c1 = training.e2e_tcp_vel_with_reference(quick)
            f2, c2 = training.e2e("apf", quick)
            return {**f1, **f2}, {"tcp_vel": c1, "apf": c2}
        section("e2e", e2e)
    for name in OPTIONAL:
        if name in sections:
            section(name, lambda name=name: (lambda f, c: (f, {"tcp_vel": c}))(
                *training.e2e_tcp_vel_with_reference(quick, name)))
    if "rss" in sections:
        section("rss", lambda: training.rss(quick))
    if "multirun" in sections:
        from parl_bench import multirun
        section("multirun", lambda: multirun.run(quick))
    from parl_bench import report
    paper = paper_protocol() if "e2e" in sections else None
    baseline = baseline_protocol() if any(s in sections for s in ("e2e", *OPTIONAL)) else None
    report.add_projections(figs, ctx, paper, baseline)
    targets = report.evaluate_targets(figs)
    meta["loadavg_end"] = list(os.getloadavg())
    meta["wall_s"] = round(time.perf_counter() - t_start, 2)
    doc = {"meta": meta, "figures": figs, "targets": targets, "context": ctx, "paper_protocol": paper,
           "baseline_protocol": baseline}
    path = report.write_json(out, doc)
    print(report.table(figs, targets, meta))
    print(f"\nbench: wrote {path} and {Path(out) / 'latest.json'} ({meta['wall_s']} s)")
    return doc


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m parl_bench", description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true",
                   help="smaller counts: still minutes (223 s measured on the 2-core development machine)")
    p.add_argument("--out", default="outputs/bench", help="directory of bench_<timestamp>.json and latest.json")
    p.add_argument("--only", default=",".join(SECTIONS),
                   help=f"comma-separated subset of {','.join(SECTIONS + OPTIONAL)} (default: all but "
                        f"{','.join(OPTIONAL)})")
    p.add_argument("--profile", action="store_true",
                   help="write cProfile reports and the 1 kHz loop breakdown instead of the bench")
    a = p.parse_args(argv)
    if a.profile:
        from parl_bench import profile
        profile.run(Path(a.out), quick=a.quick)
        return 0
    sections = [s.strip() for s in a.only.split(",") if s.strip()]
    bad = sorted(set(sections) - set(SECTIONS) - set(OPTIONAL))
    if bad:
        p.error(f"--only: unknown section(s) {bad}; allowed: {', '.join(SECTIONS + OPTIONAL)}")
    run(a.quick, Path(a.out), sections)
    return 0
