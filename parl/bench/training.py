"""Sections 5-6: end-to-end training throughput (parl.training.loop.train on a composed Hydra
config) with the wall time split into collection, SAC updates, replay sampling/extension,
evaluation and checkpointing, and the peak RSS of training runs in child processes.

The split is measured from outside the loop: for the duration of a run the names the loop
module looks up (Collector, sac_update, evaluate, TensorDictReplayBuffer, save_atomic) are
replaced by timing wrappers around the real objects, and put back afterwards. Nothing in the
loop changes; the wrappers cost a perf_counter pair per call.
"""
from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def compose(overrides: list[str]):
    from hydra import compose as hydra_compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from parl.config import validate
    from parl.main import CONF_DIR
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
            cfg = hydra_compose(config_name="config", overrides=overrides)
    finally:
        GlobalHydra.instance().clear()
    validate(cfg)
    return cfg


class LoopInstrument:
    """Context manager: times the loop's collection, updates, replay buffer, evaluation and
    checkpoint calls of one train() run."""

    def __init__(self):
        self.t = defaultdict(float)
        self.calls = defaultdict(int)
        self.eval_physics_steps = 0
        self.first_update_at: float | None = None
        self.eval_spans: list[tuple[float, float]] = []

    def _timed(self, key, fn):
        def wrapper(*a, **k):
            t0 = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                self.t[key] += time.perf_counter() - t0
                self.calls[key] += 1
        return wrapper

    def __enter__(self):
        import parl.training.loop as loop
        self._loop = loop
        self._saved = {k: getattr(loop, k) for k in ("Collector", "sac_update", "evaluate",
                                                      "TensorDictReplayBuffer", "save_atomic")}
        inst = self
        real_collector, real_update, real_eval = (self._saved["Collector"], self._saved["sac_update"],
                                                  self._saved["evaluate"])
        real_rb = self._saved["TensorDictReplayBuffer"]

        def collector(*a, **k):
            c = real_collector(*a, **k)
            inner = c.iterator

            def iterator():
                gen = inner()
                while True:
                    t0 = time.perf_counter()
                    try:
                        batch = next(gen)
                    except StopIteration:
                        return
                    finally:
                        inst.t["collect"] += time.perf_counter() - t0
                    inst.calls["collect"] += 1
                    yield batch
            c.iterator = iterator
            return c

        def sac_update(*a, **k):
            t0 = time.perf_counter()
            if inst.first_update_at is None:
                inst.first_update_at = t0
            try:
                return real_update(*a, **k)
            finally:
                inst.t["update"] += time.perf_counter() - t0
                inst.calls["update"] += 1

        def evaluate(*a, **k):
            t0 = time.perf_counter()
            rows, trajs = real_eval(*a, **k)
            t1 = time.perf_counter()
            inst.t["eval"] += t1 - t0
            inst.calls["eval"] += 1
            inst.eval_spans.append((t0, t1))
            inst.eval_physics_steps += sum(len(tr["t"]) for tr in trajs)
            return rows, trajs

        class TimedReplayBuffer(real_rb):
            def sample(self, *a, **k):
                return inst._timed("rb_sample", super().sample)(*a, **k)

            def extend(self, *a, **k):
                return inst._timed("rb_extend", super().extend)(*a, **k)

        loop.Collector = collector
        loop.sac_update = sac_update
        loop.evaluate = evaluate
        loop.TensorDictReplayBuffer = TimedReplayBuffer
        loop.save_atomic = self._timed("checkpoint", self._saved["save_atomic"])
        return self

    def __exit__(self, *exc):
        for k, v in self._saved.items():
            setattr(self._loop, k, v)
        return False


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
    ov = [f"action={action}", "logger=none", "progress=false", "seed=0", "budget.unit=physics_steps", f"budget.amount={budget}",
          f"algo.warmup_decisions={warm}", f"algo.batch_size={batch}", "eval.grid_mm=[0.0]", "eval.trials=1",
          f"eval.every={every}", "eval.at_start=false"]
    if quick:   # 4 s episodes (paper: 20 s) keep the one evaluation episode short
        ov += ["env.task.timeout=4.0", "env.task.success_hold=1.0"]
    return ov, {"budget_physics_steps": budget, "warmup_decisions": warm, "batch_size": batch,
                "eval_every_physics_steps": every}


def e2e(action: str, quick: bool, extra: tuple[str, ...] = (), section: str = "e2e") -> tuple[dict, dict]:
    from parl.training.loop import train
    overrides, info = e2e_overrides(action, quick)
    overrides = overrides + list(extra)
    cfg = compose(overrides)
    with tempfile.TemporaryDirectory(prefix=f"parl_bench_{action}_") as tmp:
        t0 = time.perf_counter()
        c0 = time.process_time()
        with LoopInstrument() as inst:
            summary = train(cfg, Path(tmp) / "run")
        wall = time.perf_counter() - t0
        cpu = time.process_time() - c0
        t_end = t0 + wall
    if summary["updates"] == 0:
        raise RuntimeError(f"bench: the {action} end-to-end run made no gradient step ({info})")
    p = f"{section}.{action}."
    figs = {p + "wall_s": wall,
            p + "physics_steps_per_s": summary["physics_steps"] / wall,
            p + "physics_steps_per_cpu_s": summary["physics_steps"] / cpu,
            p + "grad_steps_per_s": summary["updates"] / wall,
            p + "decisions_per_s": summary["decisions"] / wall,
            p + "collection_physics_steps_per_s": summary["physics_steps"] / inst.t["collect"],
            p + "update_rate_in_loop": summary["updates"] / inst.t["update"],
            p + "eval_physics_steps_per_s": inst.eval_physics_steps / inst.t["eval"]}
    accounted = 0.0
    for k in ("collect", "update", "rb_sample", "rb_extend", "eval", "checkpoint"):
        figs[p + f"share.{k}"] = inst.t[k] / wall
        accounted += inst.t[k]
    figs[p + "share.other"] = (wall - accounted) / wall
    # Steady state: from the first gradient step to the end, evaluations taken out.
    start = inst.first_update_at
    eval_after = sum(min(b, t_end) - max(a, start) for a, b in inst.eval_spans if b > start)
    steady = t_end - start - eval_after
    figs[p + "grad_steps_per_s_steady"] = summary["updates"] / steady
    ctx = {**info, "overrides": overrides, "physics_steps": summary["physics_steps"],
           "decisions": summary["decisions"], "updates": summary["updates"], "episodes": summary["episodes"],
           "eval_physics_steps": inst.eval_physics_steps, "evals": inst.calls["eval"],
           "seconds": {k: round(v, 3) for k, v in inst.t.items()}, "calls": dict(inst.calls),
           "warmup_s": start - t0, "steady_s": steady, "cpu_s": cpu}
    return figs, ctx


def e2e_tcp_vel_with_reference(quick: bool, loss: str = "fast") -> tuple[dict, dict]:
    """tcp_vel end-to-end run bracketed by standalone sac_update probes of the same networks and
    batch size, so the e2e/standalone ratio compares rates taken minutes, not sections, apart.
    loss="torchrl": the same with algo=sac_torchrl (section e2e_torchrl, the stock SACLoss path)."""
    from parl.bench import sac as sac_bench
    secs = 1.0 if quick else 6.0
    section = "e2e" if loss == "fast" else f"e2e_{loss}"
    extra = () if loss == "fast" else (f"algo=sac_{loss}",)
    sac = sac_bench.build("tcp_vel", loss=loss)
    before, sac, batches = sac_bench.update_rate_probe(secs, sac, sac_bench.random_batches(8))
    figs, ctx = e2e("tcp_vel", quick, extra, section)
    after, _, _ = sac_bench.update_rate_probe(secs, sac, batches)
    ref = (before.units["updates"] + after.units["updates"]) / (before.wall + after.wall)
    p = f"{section}.tcp_vel."
    figs[p + "reference_sac_updates_per_s"] = ref
    figs[p + "grad_steps_over_reference"] = figs[p + "grad_steps_per_s"] / ref
    figs[p + "grad_steps_steady_over_reference"] = figs[p + "grad_steps_per_s_steady"] / ref
    ctx["reference_probe_updates_per_s"] = {"before": before.units["updates"] / before.wall,
                                            "after": after.units["updates"] / after.wall}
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

