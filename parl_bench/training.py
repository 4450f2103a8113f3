"""Sections 5-6: end-to-end training throughput (parl.training.loop.train on a composed Hydra
config) with the wall time split into collection, SAC updates, replay sampling/extension,
evaluation and checkpointing, and the peak RSS of training runs in child processes.

The split comes from the loop's own timed blocks: train(cfg, run_dir, timer=LoopTimer())
(parl.training.timing) times collect, update, rb_sample, rb_extend, eval and checkpoint and
counts the evaluation's physics steps; a block costs a perf_counter pair.
"""
from __future__ import annotations

import contextlib
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from parl_bench.timing import iqr
from parl.config import compose
from parl.training.timing import LoopTimer

ROOT = Path(__file__).resolve().parents[1]


BLOCKS = ("collect", "update", "rb_sample", "rb_extend", "eval", "checkpoint")   # parl.training.timing


def e2e_overrides(action: str, quick: bool) -> tuple[list[str], dict]:
    """Paper networks, batch and learner settings of `action`; short budget, small warm-up and a
    one-episode evaluation (grid position 0, paper timeout), so a run lasts seconds to a minute."""
    if action == "apf":
        # One decision = 2000 physics steps: updates start after batch_size decisions, so the
        # quick mode (8 decisions) uses a batch of 4 to make a few gradient steps at all.
        # (A budget must leave >= batch_size decisions after the warm-up: parl.config validates it.)
        budget, warm, batch = (2000 * 8, 2, 4) if quick else (2000 * 512, 256, 256)
    else:
        budget, warm, batch = (16 * 320, 64, 256) if quick else (16 * 1500, 300, 256)
    every = budget if quick else budget // 2
    # ~experiment: no preset (not the default quick), so the learner values are conf/tuned/<action>/base.yaml's, as
    # every earlier bench measured them
    ov = ["~experiment", f"action={action}", "logger=none", "progress=false", "seed=0", "budget.unit=physics_steps",
          f"budget.amount={budget}",
          f"algo.warmup_decisions={warm}", f"algo.batch_size={batch}", "eval.grid_mm=[0.0]", "eval.trials=1",
          f"eval.every={every}", "eval.at_start=false"]
    if quick:   # 4 s episodes (paper: 20 s) keep the one evaluation episode short
        ov += ["env.task.timeout=4.0", "env.task.success_hold=1.0"]
    return ov, {"budget_physics_steps": budget, "warmup_decisions": warm, "batch_size": batch,
                "eval_every_physics_steps": every}


class ProbingTimer(LoopTimer):
    """The loop's LoopTimer, plus a probe of the bare update run between two blocks: before every
    `every`-th collect block once gradient steps have started, `probe()` (a Sample of a few
    sac_update calls on a separate SAC of the same networks, so the run's own learning is
    untouched) runs and its span is kept. The loop's rate in each stretch between two probes over
    the rate of the two probes around it is one round of an interleaved comparison: a change of
    the machine's speed during the run (this VM's moves by up to 2x within a minute) hits both
    sides of a round alike. e2e() takes the probes' time out of every figure of the run."""

    def __init__(self, probe, every: int, spans_of=("eval",)):
        super().__init__(spans_of)
        self._probe, self._every, self._collects = probe, int(every), 0
        self.probes: list[tuple[float, float, int, object]] = []   # (start, end, updates before, Sample)

    @contextlib.contextmanager
    def block(self, name: str):
        if name == "collect" and self.calls.get("update", 0) > 0:
            self._collects += 1
            if self._collects % self._every == 0:
                t0 = time.perf_counter()
                sample = self._probe()
                self.probes.append((t0, time.perf_counter(), self.calls["update"], sample))
        with super().block(name):
            yield

    def round_ratios(self) -> list[float]:
        """Per stretch between consecutive probes: gradient steps/s (evaluation spans out) over the
        mean update rate of the two probes."""
        out = []
        for (_, a1, ua, sa), (b0, _, ub, sb) in zip(self.probes, self.probes[1:]):
            dt = b0 - a1 - _overlap(self.spans.get("eval", []), a1, b0)
            if ub > ua and dt > 0:
                ref = 0.5 * (sa.units["updates"] / sa.wall + sb.units["updates"] / sb.wall)
                out.append((ub - ua) / dt / ref)
        return out


def _overlap(spans, a: float, b: float) -> float:
    """Seconds of the (start, end) spans inside [a, b]."""
    return sum(max(0.0, min(e, b) - max(s, a)) for s, e in spans)


def e2e(action: str, quick: bool, extra: tuple[str, ...] = (), section: str = "e2e",
        timer: LoopTimer | None = None) -> tuple[dict, dict]:
    """One short training run of `action` timed block by block. timer: a ProbingTimer to interleave
    bare-update probes (their time is taken out of the run's wall and CPU time)."""
    from parl.training.loop import train
    overrides, info = e2e_overrides(action, quick)
    overrides = overrides + list(extra)
    cfg = compose(overrides)
    timer = timer or LoopTimer(spans_of=("eval",))
    with tempfile.TemporaryDirectory(prefix=f"parl_bench_{action}_") as tmp:
        t0 = time.perf_counter()
        c0 = time.process_time()
        summary = train(cfg, Path(tmp) / "run", timer=timer)
        t_end = time.perf_counter()
        cpu = time.process_time() - c0
    probes = getattr(timer, "probes", [])
    probe_wall = sum(b - a for a, b, _, _ in probes)
    wall = t_end - t0 - probe_wall
    cpu -= sum(s.cpu for _, _, _, s in probes)
    if summary["updates"] == 0:
        raise RuntimeError(f"bench: the {action} end-to-end run made no gradient step ({info})")
    t, eval_steps = timer.seconds, int(timer.counts["eval_physics_steps"])
    p = f"{section}.{action}."
    figs = {p + "wall_s": wall,
            p + "physics_steps_per_s": summary["physics_steps"] / wall,
            p + "physics_steps_per_cpu_s": summary["physics_steps"] / cpu,
            p + "grad_steps_per_s": summary["updates"] / wall,
            p + "decisions_per_s": summary["decisions"] / wall,
            p + "collection_physics_steps_per_s": summary["physics_steps"] / t["collect"],
            p + "update_rate_in_loop": summary["updates"] / t["update"],
            p + "eval_physics_steps_per_s": eval_steps / t["eval"]}
    accounted = 0.0
    for k in BLOCKS:
        figs[p + f"share.{k}"] = t[k] / wall
        accounted += t[k]
    figs[p + "share.other"] = (wall - accounted) / wall
    # Outside the loop's blocks: paid once per run (report.one_off_s); probes only run between blocks.
    setup = min(timer.first_start.values()) - t0
    teardown = t_end - timer.last_end
    # Steady state: from the first gradient step to the end, evaluations taken out.
    start = timer.first_start["update"]
    steady = t_end - start - _overlap(timer.spans["eval"], start, t_end) - _overlap(
        [(a, b) for a, b, _, _ in probes], start, t_end)
    figs[p + "grad_steps_per_s_steady"] = summary["updates"] / steady
    ctx = {**info, "overrides": overrides, "physics_steps": summary["physics_steps"],
           "decisions": summary["decisions"], "updates": summary["updates"], "episodes": summary["episodes"],
           "eval_physics_steps": eval_steps, "evals": timer.calls["eval"],
           "seconds": {k: round(v, 3) for k, v in t.items()}, "calls": dict(timer.calls),
           "warmup_s": start - t0, "steady_s": steady, "cpu_s": cpu, "setup_s": setup, "teardown_s": teardown}
    return figs, ctx


# Where the pressing episode's peg lands: 20 mm beside the hole, on the block's top face.
PRESS_HOLE_OFFSET_M = (0.02, 0.0)


def eval_in_contact(quick: bool, extra=()) -> tuple[float, dict]:
    """Seconds per decision of an evaluation episode spent pressing on the block, the costly case
    of the projection's evaluation term: the e2e run's one evaluation episode comes from a barely
    trained policy that mostly moves in free space, while failing baseline policies rest on the
    block until the timeout (docs/results/bench_2026-12-20), where a decision's physics costs ~3x.
    The policy is the e2e run's actor (its config: sizes, activation) with its output layer set to
    command the full downward speed; the hole is offset so the peg lands beside it. Also returns
    the fraction of ticks with > 1 N contact force, to show the episode was in contact."""
    import numpy as np
    import torch

    from parl.agents.deterministic import plain_policy
    from parl.agents.sac import make_actor_critic
    from parl.config import env_kwargs
    from parl.rollout.grid import run_grid_episode
    from parl.envs.factory import make_env

    cfg = compose(e2e_overrides("tcp_vel", quick)[0] + list(extra))
    env = make_env(**env_kwargs(cfg), seed=0)
    actor, _ = make_actor_critic(env, tuple(cfg.algo.hidden_sizes), cfg.algo.activation)
    policy = plain_policy(actor)
    last = [m for m in policy.layers if isinstance(m, torch.nn.Linear)][-1]
    with torch.no_grad():   # tanh(-3) = -0.995 of the downward speed bound, whatever the observation
        last.weight.zero_()
        last.bias.zero_()
        last.bias[2] = -3.0
    hole = np.array(PRESS_HOLE_OFFSET_M)
    run_grid_episode(env, policy, 0, hole)   # warm-up (numba dispatch, allocator)
    t0 = time.perf_counter()
    traj, _ = run_grid_episode(env, policy, 0, hole)
    dt = time.perf_counter() - t0
    decisions = len(traj["t"]) / env.base_env.interface.decision_steps
    force = np.linalg.norm(traj["force"][:, :3], axis=1)
    return dt / decisions, {"decisions": decisions, "hole_offset_m": list(PRESS_HOLE_OFFSET_M),
                            "ticks_over_1n": float((force > 1.0).mean()), "median_force_n": float(np.median(force))}


# The tcp_vel end-to-end variants: bench section -> (extra overrides, the probe's loss and matmul
# precision, the sac section's case whose 27/9 over 15/3 rate scales VICES in the projection,
# projection prefix). "e2e" is the training default; the others run only when named in --only.
E2E_VARIANTS = {
    "e2e": {"overrides": (), "loss": "fast", "precision": "fp32", "case": "train", "prefix": "projection."},
    "e2e_torchrl": {"overrides": ("algo=sac_torchrl",), "loss": "torchrl", "precision": "fp32", "case": "torchrl",
                    "prefix": "projection_torchrl."},
    "e2e_bf16": {"overrides": ("algo.matmul_precision=bf16",), "loss": "fast", "precision": "bf16",
                 "case": "train_bf16", "prefix": "projection_bf16."},
}


# Interleaved probes of the e2e run (ProbingTimer): updates per probe, batches between probes.
PROBE_UPDATES, PROBE_EVERY = {True: 3, False: 10}, {True: 2, False: 4}


def e2e_tcp_vel_with_reference(quick: bool, section: str = "e2e") -> tuple[dict, dict]:
    """tcp_vel end-to-end run with standalone sac_update probes of the same networks (the run's
    hidden sizes and critic LayerNorm), loss, matmul precision and batch size: bracketing it
    (grad_steps_steady_over_reference: the rates taken ~a minute apart) and interleaved with its
    batches (grad_steps_steady_over_interleaved_probe: median of the per-round ratios, the figure
    that stays put when the machine's speed moves during the run). `section`: a key of
    E2E_VARIANTS (e2e_torchrl: algo=sac_torchrl, the stock SACLoss path; e2e_bf16:
    algo.matmul_precision=bf16)."""
    from parl_bench import sac as sac_bench
    v = E2E_VARIANTS[section]
    secs = 1.0 if quick else 6.0
    extra = v["overrides"]
    # The probes' networks as the e2e run's config builds them (LayerNorm critics by default since
    # the second equal-time sweep): a probe without them would flatter the bare update by ~15 %.
    algo = compose(e2e_overrides("tcp_vel", quick)[0] + list(extra)).algo
    sac = sac_bench.build("tcp_vel", hidden=tuple(algo.hidden_sizes), loss=v["loss"], matmul_precision=v["precision"],
                          critic_layer_norm=bool(algo.get("critic_layer_norm", False)))
    before, sac, batches = sac_bench.update_rate_probe(secs, sac, sac_bench.random_batches(8))
    timer = ProbingTimer(lambda: sac_bench.loss_block(sac, batches, PROBE_UPDATES[quick]), PROBE_EVERY[quick])
    figs, ctx = e2e("tcp_vel", quick, extra, section, timer=timer)
    after, _, _ = sac_bench.update_rate_probe(secs, sac, batches)
    ref = (before.units["updates"] + after.units["updates"]) / (before.wall + after.wall)
    p = f"{section}.tcp_vel."
    figs[p + "eval_decision_in_contact_s"], ctx["eval_in_contact"] = eval_in_contact(quick, extra)
    figs[p + "reference_sac_updates_per_s"] = ref
    figs[p + "grad_steps_over_reference"] = figs[p + "grad_steps_per_s"] / ref
    figs[p + "grad_steps_steady_over_reference"] = figs[p + "grad_steps_per_s_steady"] / ref
    ctx["reference_probe_updates_per_s"] = {"before": before.units["updates"] / before.wall,
                                            "after": after.units["updates"] / after.wall}
    rounds = timer.round_ratios()
    if rounds:
        figs[p + "grad_steps_steady_over_interleaved_probe"] = statistics.median(rounds)
        ctx["interleaved_probe"] = {"rounds": len(rounds), "iqr": list(iqr(rounds)), "min": min(rounds),
                                    "max": max(rounds), "updates_per_probe": PROBE_UPDATES[quick],
                                    "batches_between_probes": PROBE_EVERY[quick],
                                    "probe_updates_per_s": [s.units["updates"] / s.wall for *_, s in timer.probes]}
    return figs, ctx


# Linux carries a process's RSS high-water mark across fork+exec: a child forked from this
# (large) bench process would report at least the bench's own RSS. So a small launcher (python -S,
# stdlib only) is started first; it forks the training run and reports RUSAGE_CHILDREN, i.e. the
# peak RSS of that run alone.
_LAUNCHER = """
import json, resource, subprocess, sys
p = subprocess.run(sys.argv[1:], stdout=subprocess.DEVNULL)
print(json.dumps({"returncode": p.returncode,
                  "child_maxrss_kib": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss,
                  "launcher_maxrss_kib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss}))
"""


def child_peak_rss(overrides: list[str], timeout: float = 600.0) -> tuple[float, float, dict]:
    """Runs `python -m parl.main <overrides>` as a child of a small launcher; returns (peak RSS of
    the training process in MiB, wall s, launcher report)."""
    import json
    with tempfile.TemporaryDirectory(prefix="parl_bench_rss_") as tmp:
        cmd = [sys.executable, "-S", "-c", _LAUNCHER,
               sys.executable, "-m", "parl.main", *overrides, f"hydra.run.dir={tmp}/run"]
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=timeout)
        wall = time.perf_counter() - t0
    lines = proc.stdout.strip().splitlines()
    rep = json.loads(lines[-1]) if proc.returncode == 0 and lines else {}
    if rep.get("returncode") != 0:
        raise RuntimeError(f"bench: child training {' '.join(overrides)} failed ({rep or proc.returncode}):\n"
                           f"{proc.stderr[-2000:]}")
    return rep["child_maxrss_kib"] / 1024.0, wall, rep   # Linux: ru_maxrss in KiB


def rss(quick: bool) -> tuple[dict, dict]:
    # Quick: the smoke run cut to 2000 physics steps (mostly interpreter and library start-up).
    runs = {"smoke": ["experiment=smoke", "action=tcp_vel"] + (["budget.amount=2000"] if quick else [])}
    if not quick:
        # Paper networks, batch and replay capacity (200k decisions, allocated on first extend).
        runs["paper_size"] = ["action=tcp_vel", "logger=none", "progress=false", "budget.unit=physics_steps", "budget.amount=8000",
                              "algo.warmup_decisions=256", "eval.grid_mm=[0.0]", "eval.trials=1",
                              "eval.every=8000"]
    figs, ctx = {}, {}
    for name, ov in runs.items():
        mib, wall, rep = child_peak_rss(ov)
        figs[f"rss.{name}_peak_mib"] = mib
        ctx[name] = {"overrides": ov, "child_wall_s": wall, "launcher_peak_mib": rep["launcher_maxrss_kib"] / 1024.0}
    return figs, ctx

