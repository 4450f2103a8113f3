"""The performance bench (top-level parl_bench/, not installed): `python -m parl_bench --quick` end
to end (JSON layout, every figure positive and finite; no timing thresholds: the machine may be
loaded), the plain-PyTorch SAC reference against TorchRL's loss, the timing helpers, and the
loop's timed blocks the bench reads (parl.training.timing)."""
from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from parl_bench import report, sac as sac_bench
from parl_bench.timing import Sample, interleave, rate, ratio
from parl.agents.cpu_bf16 import has_native_bf16

ROOT = Path(__file__).resolve().parents[1]
INTERFACES = ("apf", "tcp_vel", "tcp_pose", "vices")
# The bf16 end-to-end run is part of the quick bench test only where the CPU computes bf16 natively
# (AVX-512 BF16 / AMX): emulated it takes minutes and measures the emulation (docs/performance.md).
NATIVE_BF16 = bool(has_native_bf16())


def expected_figures(bf16_e2e: bool = True) -> list[str]:
    keys = []
    for st in ("contact", "free"):
        for case in ("raw", "split", "controlled"):
            keys += [f"physics.{st}.{case}_steps_per_s", f"physics.{st}.{case}_steps_per_cpu_s"]
        keys += [f"physics.{st}.controlled_over_raw", f"physics.{st}.controlled_over_raw_cpu",
                 f"physics.{st}.split_over_raw"]
    for name in INTERFACES:
        for path in ("bare", "env_step", "base", "torchrl"):
            keys += [f"env.{name}.{path}_decisions_per_s", f"env.{name}.{path}_physics_steps_per_s"]
        keys += [f"env.{name}.torchrl_over_bare", f"env.{name}.torchrl_over_bare_cpu",
                 f"env.{name}.env_step_over_bare", f"env.{name}.base_over_bare"]
    for size in sac_bench.SIZES:
        for case in sac_bench.CASES:
            keys += [f"sac.{size}.{case}_updates_per_s", f"sac.{size}.{case}_updates_per_cpu_s"]
        keys += [f"sac.{size}.{r}" for r in ("train_over_plain", "torchrl_over_plain", "train_over_torchrl",
                                               "train_bf16_over_plain_bf16", "train_bf16_over_train",
                                               "train_over_plain_cpu")]
    keys += ["sac.train_over_plain_min"]
    for a in ("tcp_vel", "apf"):
        keys += [f"e2e.{a}.{k}" for k in ("wall_s", "physics_steps_per_s", "physics_steps_per_cpu_s",
                                          "grad_steps_per_s", "grad_steps_per_s_steady", "decisions_per_s",
                                          "collection_physics_steps_per_s", "update_rate_in_loop",
                                          "eval_physics_steps_per_s")]
        keys += [f"e2e.{a}.share.{k}" for k in ("collect", "update", "rb_sample", "rb_extend", "eval",
                                                "checkpoint", "other")]
    if bf16_e2e:   # the optional bf16 variant of the tcp_vel run (the test names it in --only), its projections
        keys += [f"e2e_bf16.tcp_vel.{k}" for k in ("wall_s", "grad_steps_per_s_steady", "update_rate_in_loop",
                                                   "grad_steps_steady_over_reference", "share.update", "share.eval")]
        keys += ["projection_bf16.baseline_full_free_core_s", "projection_bf16.comparison_12_runs_2_jobs_s"]
        keys += ["e2e_bf16.tcp_vel.grad_steps_steady_over_interleaved_probe",
                 "e2e_bf16.tcp_vel.eval_decision_in_contact_s", "projection_bf16.baseline_full_free_core_s_eval_in_contact"]
    keys += ["e2e.tcp_vel.eval_decision_in_contact_s", "projection.baseline_full_free_core_s_eval_in_contact"]
    keys += ["e2e.tcp_vel.reference_sac_updates_per_s", "e2e.tcp_vel.grad_steps_over_reference",
             "e2e.tcp_vel.grad_steps_steady_over_reference", "e2e.tcp_vel.grad_steps_steady_over_interleaved_probe",
             "rss.smoke_peak_mib",
             "projection.apf_5e6_wall_s", "projection.apf_5e6_wall_s_paper_eval",
             "projection.baseline_full_wall_s", "projection.baseline_full_free_core_s",
             "projection.comparison_12_runs_2_jobs_s",
             *[f"projection.baseline_full.share.{k}" for k in ("collect", "update", "eval", "checkpoint")],
             *MULTIRUN_FIGURES]
    return keys


MULTIRUN_FIGURES = ["multirun.one_job_wall_s", "multirun.two_jobs_wall_s", "multirun.two_job_speedup"]


@pytest.mark.long
@pytest.mark.slow
def test_quick_bench_writes_complete_positive_json(tmp_path):
    out = tmp_path / "bench"
    from parl_bench import SECTIONS
    # every default section (+ bf16 e2e) but multirun: its two parl.main runs are whole trainings that
    # the sweep tests run already; its arithmetic is test_multirun_section_times_one_job_against_two
    only = ",".join((*(x for x in SECTIONS if x != "multirun"), *(("e2e_bf16",) if NATIVE_BF16 else ())))
    proc = subprocess.run([sys.executable, "-m", "parl_bench", "--quick", "--only", only, "--out", str(out)], cwd=ROOT,
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    files = sorted(out.glob("bench_*.json"))
    assert len(files) == 1 and (out / "latest.json").is_file()
    doc = json.loads(files[0].read_text())
    assert json.loads((out / "latest.json").read_text()) == doc
    assert set(doc) >= {"meta", "figures", "targets", "context", "paper_protocol"}
    meta = doc["meta"]
    assert meta["quick"] is True and meta["torch_num_threads"] == 1
    figs = doc["figures"]
    missing = sorted(set(expected_figures(NATIVE_BF16)) - set(MULTIRUN_FIGURES) - set(figs))
    assert not missing, missing
    bad = {k: v for k, v in figs.items() if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0)}
    assert not bad, bad
    # Shares of the end-to-end wall time add up to the whole run.
    for p in ("e2e.tcp_vel", "e2e.apf", *(("e2e_bf16.tcp_vel",) if NATIVE_BF16 else ())):
        assert sum(v for k, v in figs.items() if k.startswith(f"{p}.share.")) == pytest.approx(1.0)
    # The contact state really is in contact, and the free one is not.
    ctx = doc["context"]["physics"]
    assert min(lo for lo, hi in ctx["contact_ncon_at_block_end"].values()) > 0
    assert max(hi for lo, hi in ctx["free_ncon_at_block_end"].values()) == 0
    # Every target is evaluated, with its status (met / below target / above target) on stdout.
    assert [t["figure"] for t in doc["targets"]] == [t[1] for t in report.TARGETS]
    not_run = set(MULTIRUN_FIGURES) | (set() if NATIVE_BF16 else set(expected_figures(True)) - set(expected_figures(False)))
    for t in doc["targets"]:   # a target of a section not run is n/a, every other one evaluated
        if t["figure"] in not_run:
            assert t["pass"] is None and report.target_status(t) == "n/a"
        else:
            assert isinstance(t["pass"], bool) and math.isfinite(t["value"]), t
    for t in doc["targets"]:
        assert f"{report.target_status(t):<12}  {t['target']}" in proc.stdout
    for k in figs:
        assert k in proc.stdout


@pytest.mark.parametrize("loss_name,layer_norm", [("torchrl", False), ("fast", False), ("torchrl", True), ("fast", True)])
def test_plain_oracle_matches_the_loss_modules_losses_and_gradients(loss_name, layer_norm):
    """Same weights and the same torch seed: the plain reference (parl_bench/plain_sac.py) computes
    the losses and gradients of TorchRL's SACLoss and of FastSACLoss, so the bench compares
    implementations of one computation."""
    from parl.agents.sac import make_actor_critic, make_sac
    from parl.envs.factory import make_env
    oracle = sac_bench.load_oracle()
    torch.manual_seed(0)
    env = make_env(action="tcp_vel", seed=0)
    actor, qvalue = make_actor_critic(env, (64, 64), critic_layer_norm=layer_norm)
    loss, _, _ = make_sac(actor, qvalue, sac_bench.GAMMA, sac_bench.TAU, sac_bench.LR, alpha_init=0.5, loss=loss_name)
    if layer_norm:   # scale/shift away from 1/0, distinct per critic
        with torch.no_grad():
            for k, v in loss.qvalue_network_params.flatten_keys().items():
                if k.split(".")[1] in ("1", "4"):
                    v.add_(torch.randn_like(v) * 0.3)
    plain = oracle.PlainSAC(15, 3, (64, 64), sac_bench.GAMMA, alpha_init=0.5,
                            critic_layer_norm=layer_norm).load_from_sacloss(loss)
    batch = sac_bench.random_batches(1, batch=32)[0]
    torch.manual_seed(7)
    out = loss(batch.clone())
    torch.manual_seed(7)
    la, lq, lal, alpha = plain.losses(*oracle.plain_args(batch))
    for mine, theirs in ((la, "loss_actor"), (lq, "loss_qvalue"), (lal, "loss_alpha"), (alpha, "alpha")):
        assert mine.item() == pytest.approx(out[theirs].item(), rel=1e-5, abs=1e-6), theirs
    (out["loss_actor"] + out["loss_qvalue"] + out["loss_alpha"]).backward()
    (la + lq + lal).backward()
    g_actor = [p.grad for p in loss.actor_network_params.flatten_keys().values()]
    for p, g in zip([p for wb in plain.actor for p in wb], g_actor, strict=True):
        torch.testing.assert_close(p.grad, g, rtol=1e-4, atol=1e-6)
    g_q = [p.grad for p in loss.qvalue_network_params.flatten_keys().values()]
    for p, g in zip(plain.q_flat, g_q, strict=True):
        torch.testing.assert_close(p.grad, g, rtol=1e-4, atol=1e-6)
    assert plain.log_alpha.grad.item() == pytest.approx(loss.log_alpha.grad.item(), rel=1e-5)


def test_plain_oracle_update_moves_targets_and_returns_finite_losses():
    oracle = sac_bench.load_oracle()
    plain = oracle.PlainSAC(15, 3, hidden=(32, 32))
    before = [p.clone() for p in plain.q_target_flat]
    info = plain.update(*oracle.plain_args(sac_bench.random_batches(1, batch=16)[0]))
    assert all(math.isfinite(float(v)) for v in info.values())
    after = plain.q_target_flat
    assert all(not torch.equal(a, b) for a, b in zip(after, before))
    assert all(not p.requires_grad for p in after) and all(p.requires_grad for p in plain.q_flat)


UNIT_OF_SUFFIX = [("_per_cpu_s", "1/s (cpu)"), ("_per_s", "1/s"), ("_in_loop", "1/s"), ("_steady", "1/s"),
                  ("_mib", "MiB")]


@pytest.mark.parametrize("key", expected_figures())
def test_every_figure_has_its_unit(key):
    unit, mul = report.unit_of(key)
    last = key.rsplit(".", 1)[-1]
    if ".share." in key:
        assert (unit, mul) == ("%", 100.0)
        return
    assert mul == 1.0
    for suffix, want in UNIT_OF_SUFFIX:
        if last.endswith(suffix):
            assert unit == want, (key, unit)
            return
    if "_over_" in last or "speedup" in last:
        assert unit == "x", (key, unit)
    else:   # every other figure is a duration: wall_s, *_free_core_s_eval_in_contact, *_in_contact_s, ...
        assert unit == "s", (key, unit)
        assert "_s" in last


def test_target_lines_give_the_figure_and_the_target_not_fail():
    figs = {"projection.baseline_full_free_core_s_eval_in_contact": 7019.5, "sac.train_over_plain_min": 0.97,
            "multirun.two_job_speedup": 1.2}
    targets = report.evaluate_targets(figs)
    meta = {"quick": True, "timestamp": "t", "torch_num_threads": 1, "cpu_count": 2, "loadavg_start": [1.0],
            "loadavg_end": [1.0]}
    text = report.table(figs, targets, meta)
    assert "FAIL" not in text and "PASS" not in text
    line = next(ln for ln in text.splitlines() if "every evaluation decision in contact (upper bound)" in ln)
    assert line.split()[0:2] == ["above", "target"] and "7019.5 s" in line and "(target <= 3600 s)" in line
    line = next(ln for ln in text.splitlines() if "2-job multirun" in ln)
    assert line.split()[0:2] == ["below", "target"] and "1.200" in line and "(target >= 1.6)" in line
    assert next(ln for ln in text.splitlines() if "the same without LayerNorm" in ln).split()[0] == "met"
    row = next(ln for ln in text.splitlines() if ln.strip().startswith("projection.baseline_full_free_core_s_eval"))
    assert row.split()[-1] == "s", row   # seconds, not "x"


def test_the_bench_is_not_part_of_the_package():
    """The bench and the second SAC implementation live in parl_bench/, which pyproject does not
    install: setuptools' package discovery with pyproject's include finds parl and its subpackages only."""
    import tomllib

    from setuptools import find_packages
    assert sac_bench.ORACLE.parent.name == "parl_bench" and sac_bench.ORACLE.is_file()
    include = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]["find"]["include"]
    assert include == ["parl", "parl.*"]
    found = find_packages(str(ROOT), include=include)
    assert "parl" in found and not any(p.split(".")[0] == "parl_bench" for p in found)
    assert not (ROOT / "parl" / "bench").exists()
    assert not any("class PlainSAC" in f.read_text() for f in (ROOT / "parl").rglob("*.py"))


def test_bench_runs_as_a_script_too():
    proc = subprocess.run([sys.executable, str(ROOT / "parl_bench" / "run.py"), "--help"], cwd="/",
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "--quick" in proc.stdout


def test_interleave_rotates_order_and_ratio_is_per_round_median():
    calls = []

    def case(name, wall):
        def run():
            calls.append(name)
            return Sample(wall, wall, {"n": 10})
        return run

    res = interleave({"a": case("a", 1.0), "b": case("b", 2.0)}, rounds=3, warmup=1)
    assert calls == ["a", "b", "a", "b", "b", "a", "a", "b"]
    assert rate(res["a"], "n") == pytest.approx(10.0) and rate(res["b"], "n") == pytest.approx(5.0)
    assert ratio(res["a"], res["b"], "n") == pytest.approx(2.0)
    # One disturbed round does not move the median.
    a = [Sample(1.0, 1.0, {"n": 1}), Sample(5.0, 1.0, {"n": 1}), Sample(1.0, 1.0, {"n": 1})]
    b = [Sample(2.0, 2.0, {"n": 1})] * 3
    assert ratio(a, b, "n") == pytest.approx(2.0)
    assert ratio(a, b, "n", clock="cpu") == pytest.approx(2.0)


def test_loop_timer_times_the_loops_blocks_without_changing_the_run(tmp_path):
    """train(timer=LoopTimer()) fills every block the bench reads and writes the rows a run without
    a timer writes."""
    import csv

    from parl.config import compose
    from parl.training.loop import train
    from parl.training.timing import LoopTimer
    cfg = compose(["action=tcp_vel", "experiment=smoke", "budget.amount=1000", "eval.every=500"])
    timer = LoopTimer()
    s = train(cfg, tmp_path / "timed", timer=timer)
    assert set(timer.seconds) == {"collect", "update", "rb_sample", "rb_extend", "eval", "checkpoint"}
    assert all(v > 0 for v in timer.seconds.values())
    assert timer.calls["update"] == s["updates"] and timer.calls["eval"] == len(timer.spans["eval"]) == 2
    assert timer.counts["eval_physics_steps"] > 0 and "update" not in timer.spans
    # last_end: the end of the loop's last block (what follows it is the run's teardown)
    assert timer.last_end >= max(b for _, b in timer.spans["eval"]) > min(timer.first_start.values())
    train(cfg, tmp_path / "plain")
    rows = lambda d, f: [{k: v for k, v in r.items() if k != "wall_time"}  # noqa: E731
                         for r in csv.DictReader(open(d / f))]
    for f in ("train.csv", "eval.csv"):
        assert rows(tmp_path / "timed", f) == rows(tmp_path / "plain", f)


def test_targets_and_projection_from_figures():
    figs = {"physics.contact.controlled_over_raw": 0.9, "env.tcp_vel.torchrl_over_bare": 0.5,
            "sac.train_over_plain_min": 0.96, "sac.train_ln_over_plain_ln_min": 0.9,
            "e2e.tcp_vel.grad_steps_steady_over_reference": 0.9,
            "e2e.tcp_vel.grad_steps_steady_over_interleaved_probe": 0.8,
            "e2e.apf.physics_steps_per_s": 20000.0, "e2e.apf.wall_s": 10.0, "e2e.apf.share.eval": 0.5,
            "e2e.apf.eval_physics_steps_per_s": 40000.0, "multirun.two_job_speedup": 1.5,
            "e2e.tcp_vel.wall_s": 20.0, "sac.tcp_vel.train_updates_per_s": 100.0,
            "sac.vices.train_updates_per_s": 80.0, "e2e.tcp_vel.eval_decision_in_contact_s": 0.005}
    # tcp_vel run: 1000 decisions, 500 updates; collect 2 s + extend 1 s + other (20 - 17) 3 s = 6 ms per
    # decision; update 9 s + sample 1 s = 20 ms per update; 2 s of evaluation over 1000 decisions
    # (16000 physics steps) = 2 ms per decision; 2 checkpoints of 2 s in all; CPU time 15 of 20 s.
    tv = {"seconds": {"collect": 2.0, "rb_extend": 1.0, "update": 9.0, "rb_sample": 1.0, "eval": 2.0,
                      "checkpoint": 2.0}, "decisions": 1000, "updates": 500, "eval_physics_steps": 16000,
          "calls": {"checkpoint": 2}, "cpu_s": 15.0}
    ctx = {"e2e": {"apf": {"evals": 2, "eval_physics_steps": 40000, "physics_steps": 100000}, "tcp_vel": tv}}
    baseline = {"decisions": 10000, "decision_steps": 16, "warmup_decisions": 2000, "evals": 3,
                "episodes_per_eval": 2, "episode_decisions_max": 100}
    report.add_projections(figs, ctx, {"evals": 21, "episodes_per_eval": 27}, baseline)
    assert figs["projection.apf_5e6_wall_s"] == pytest.approx(250.0)
    # 5e6 at 100000 / 5 s = 20000/s -> 250 s, plus 21*27*20000 steps at 40000/s -> 283.5 s.
    assert figs["projection.apf_5e6_wall_s_paper_eval"] == pytest.approx(250.0 + 283.5)
    # 10000 x 6 ms + 8000 x 20 ms + 600 eval decisions x 2 ms + 3 checkpoints x 1 s = 224.2 s
    base = 60.0 + 160.0 + 1.2 + 3.0
    assert figs["projection.baseline_full_wall_s"] == pytest.approx(base)
    assert figs["projection.baseline_full_free_core_s"] == pytest.approx(base * 0.75)
    assert figs["projection.baseline_full.share.update"] == pytest.approx(160.0 / base)
    # every evaluation decision in contact: 600 x 5 ms in place of 600 x 2 ms
    assert figs["projection.baseline_full_free_core_s_eval_in_contact"] == pytest.approx((base - 1.2 + 3.0) * 0.75)
    vices = base + 160.0 * (100.0 / 80.0 - 1.0)
    runs = 6 * base + 3 * vices + 3 * 533.5
    assert figs["projection.comparison_12_runs_2_jobs_s"] == pytest.approx(runs * 0.75 / 2.0)
    assert figs["projection.comparison_12_runs_2_jobs_measured_speedup_s"] == pytest.approx(runs * 0.75 / 1.5)
    assert not any(k.startswith("projection_bf16.") for k in figs)   # no e2e_bf16 section: no bf16 projection
    # The bf16 variant: the same tcp_vel costs with updates half as dear give its own projection.
    ctx["e2e_bf16"] = {"tcp_vel": {**tv, "seconds": {**tv["seconds"], "update": 4.5, "rb_sample": 0.5}}}
    figs.update({"e2e_bf16.tcp_vel.wall_s": 15.0, "sac.tcp_vel.train_bf16_updates_per_s": 200.0,
                 "sac.vices.train_bf16_updates_per_s": 160.0})
    report.add_projections(figs, ctx, {"evals": 21, "episodes_per_eval": 27}, baseline)
    # 10000 x (2 + 1 + (15 - 12)) / 1000 s + 8000 x 10 ms + 1.2 + 3 = 144.2 s; CPU 15 of 15 s
    assert figs["projection_bf16.baseline_full_wall_s"] == pytest.approx(60.0 + 80.0 + 1.2 + 3.0)
    assert figs["projection_bf16.baseline_full_free_core_s"] == pytest.approx(144.2)
    assert "projection_bf16.baseline_full_free_core_s_eval_in_contact" not in figs   # no bf16 contact figure
    runs_bf16 = 6 * 144.2 + 3 * (144.2 + 80.0 * 0.25) + 3 * 533.5
    assert figs["projection_bf16.comparison_12_runs_2_jobs_s"] == pytest.approx(runs_bf16 / 2.0)
    assert figs["projection.baseline_full_wall_s"] == pytest.approx(base)   # the fp32 projection unchanged
    # --only e2e_bf16 (no apf run): the run projection is made, the 12-run one (needs PA-RL's) is not
    alone = {k: v for k, v in figs.items() if k.startswith(("e2e_bf16.", "sac."))}
    report.add_projections(alone, {"e2e_bf16": ctx["e2e_bf16"]}, None, baseline)
    assert alone["projection_bf16.baseline_full_free_core_s"] == pytest.approx(144.2)
    assert "projection_bf16.comparison_12_runs_2_jobs_s" not in alone
    # A run's one-off setup and teardown (outside the loop's blocks) are counted once, not per
    # decision: 1.5 s + 0.5 s of the 3 s "other" leave 1 s in the loop -> (2 + 1 + 1) ms per decision.
    ctx_once = {"e2e": {"apf": {**ctx["e2e"]["apf"], "setup_s": 0.8, "teardown_s": 0.2},
                        "tcp_vel": {**tv, "setup_s": 1.5, "teardown_s": 0.5}}}
    once = {k: v for k, v in figs.items() if k.startswith(("e2e.", "sac.", "multirun."))}
    report.add_projections(once, ctx_once, {"evals": 21, "episodes_per_eval": 27}, baseline)
    assert once["projection.baseline_full_wall_s"] == pytest.approx(40.0 + 160.0 + 1.2 + 3.0 + 2.0)
    assert once["projection.baseline_full.share.setup"] == pytest.approx(2.0 / 206.2)
    # apf: 5e6 steps at 20000/s over the 10 s wall -> 250 s, of which 9/10 scale with the steps,
    # plus the 1 s once; with the paper's evaluations: the training rate without them, 100000 steps
    # per (5 - 1) s -> 200 s, + 1 s + 283.5 s.
    assert once["projection.apf_5e6_wall_s"] == pytest.approx(250.0 * 0.9 + 1.0)
    assert once["projection.apf_5e6_wall_s_paper_eval"] == pytest.approx(200.0 + 1.0 + 283.5)
    passed = {t["figure"]: t["pass"] for t in report.evaluate_targets(figs)}
    assert passed == {"physics.contact.controlled_over_raw": True, "env.tcp_vel.torchrl_over_bare": False,
                      "sac.train_over_plain_min": True, "sac.train_ln_over_plain_ln_min": False,
                      "e2e.tcp_vel.grad_steps_steady_over_interleaved_probe": False,
                      "e2e.tcp_vel.grad_steps_steady_over_reference": True,
                      "projection.apf_5e6_wall_s": True, "projection.baseline_full_free_core_s": True,
                      "projection.baseline_full_free_core_s_eval_in_contact": True,
                      "projection_bf16.baseline_full_free_core_s_eval_in_contact": None,
                      "projection.comparison_12_runs_2_jobs_s": True, "multirun.two_job_speedup": False,
                      "projection_bf16.baseline_full_free_core_s": True,
                      "projection_bf16.comparison_12_runs_2_jobs_s": True}


def test_probing_timer_probes_every_nth_collect_once_updates_run_and_rates_rounds():
    """ProbingTimer runs the probe before every `every`-th collect block after the first update,
    outside every block; a round's ratio is the loop's updates/s between two probes (evaluation
    spans taken out) over the mean rate of those two probes."""
    from parl_bench.timing import Sample
    from parl_bench.training import ProbingTimer
    calls = []

    def probe():
        calls.append(1)
        return Sample(0.5, 0.5, {"updates": 5})   # 10 updates/s

    t = ProbingTimer(probe, every=2)
    for _ in range(3):                   # warm-up: collect blocks before any update never probe
        with t.block("collect"):
            pass
    assert not calls
    for _ in range(4):
        with t.block("collect"):
            pass
        with t.block("update"):
            pass
    assert len(calls) == 1 and len(t.probes) == 1     # collects 5-7 follow updates: the 2nd of them probed
    assert "probe" not in t.seconds and t.calls["collect"] == 7
    # Rounds from given spans: probes end at 1 s and start at 3 s with 20 updates in between.
    s10 = Sample(1.0, 1.0, {"updates": 10})
    t.probes = [(0.0, 1.0, 0, s10), (3.0, 4.0, 20, Sample(1.0, 1.0, {"updates": 30}))]
    t.spans["eval"] = []
    assert t.round_ratios() == pytest.approx([10.0 / 20.0])    # 10 updates/s over the probes' mean 20/s
    t.spans["eval"] = [(1.5, 2.5)]                              # 1 s of evaluation inside the stretch
    assert t.round_ratios() == pytest.approx([20.0 / 20.0])


def test_multirun_section_times_one_job_against_two(monkeypatch):
    from parl_bench import multirun
    calls = []

    def timed(cmd):
        calls.append(cmd)
        return 12.5 if "seed=0,1" in cmd else 10.0   # one job 10 s, the 2-job sweep 12.5 s
    monkeypatch.setattr(multirun, "_timed", timed)
    figs, ctx = multirun.run(quick=True)
    assert figs == {"multirun.one_job_wall_s": 10.0, "multirun.two_jobs_wall_s": 12.5, "multirun.two_job_speedup": 1.6}
    one, two = calls
    assert one[1:3] == ["-m", "parl.main"] and "seed=0" in one and not any(a.startswith("hydra.sweep") for a in one)
    assert two[3] == "-m" and "hydra/launcher=local2" in two and "seed=0,1" in two
    assert set(ctx["overrides"]) <= set(one) and set(ctx["overrides"]) <= set(two)
