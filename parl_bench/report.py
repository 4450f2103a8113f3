"""Target ratios, the stdout table and the JSON files."""
from __future__ import annotations

import json
import math
import os
import re
from pathlib import Path

APF_FULL_BUDGET = 5_000_000
TARGETS = [
    # (label, figure key, op, threshold, what it says)
    ("controller+physics vs raw mj_step, in contact", "physics.contact.controlled_over_raw", ">=", 0.80,
     "PegInHoleSim.advance steps/s over raw mj_step/s, same state"),
    ("TorchRL env vs bare sim, tcp_vel (62.5 Hz)", "env.tcp_vel.torchrl_over_bare", ">=", 0.85,
     "TransformedEnv.step decisions/s over begin_decision+advance (= bare time / TorchRL time)"),
    # LayerNorm critics first: they are what training runs (conf/algo/sac.yaml critic_layer_norm: true)
    ("training SAC update vs plain PyTorch, worst size (LayerNorm critics, the default)",
     "sac.train_ln_over_plain_ln_min", ">=", 0.95,
     "make_sac+sac_update (FastSACLoss) updates/s over parl_bench/plain_sac.py, both with a LayerNorm after "
     "each hidden critic layer (algo.critic_layer_norm), batch 256, 2x256, 1 thread, min over the 15/3, 27/9 "
     "and 18/14 sizes"),
    ("the same without LayerNorm (algo.critic_layer_norm=false)", "sac.train_over_plain_min", ">=", 0.95,
     "as above, plain MLP critics on both sides"),
    ("tcp_vel end-to-end grad steps vs bare sac_update", "e2e.tcp_vel.grad_steps_steady_over_interleaved_probe",
     ">=", 0.85, "training-loop gradient steps/s after warm-up, evaluations excluded, over standalone "
     "sac_update/s: median over rounds of the stretch between two interleaved probes over those probes"),
    ("the same, probes bracketing the run", "e2e.tcp_vel.grad_steps_steady_over_reference", ">=", 0.85,
     "the steady rate over the standalone rate measured before and after the run (moves with the machine's speed)"),
    ("APF full budget (5e6 physics steps) projected wall", "projection.apf_5e6_wall_s", "<=", 300.0,
     "5e6 / measured APF end-to-end physics steps/s"),
    ("baseline full equal-time run, one free core, projected", "projection.baseline_full_free_core_s", "<=", 3600.0,
     "tcp_vel e2e per-decision/per-update/per-eval-decision costs x 312,500 decisions, 21 evaluations of 27 "
     "episodes x 1,250 decisions, scaled to CPU time"),
    ("the same, every evaluation decision in contact (upper bound)",
     "projection.baseline_full_free_core_s_eval_in_contact", "<=", 3600.0,
     "as above with each evaluation decision at the cost measured in an episode pressing on the block "
     "(parl_bench.training.eval_in_contact), as for policies that fail resting on it until the timeout"),
    ("12-run equal-time comparison, 2 jobs, projected", "projection.comparison_12_runs_2_jobs_s", "<=", 18000.0,
     "3 seeds x (tcp_vel, tcp_pose, vices, apf) runs at the projected free-core costs, over 2 jobs on 2 free cores"),
    # bf16 (algo.matmul_precision=bf16; n/a unless --only names e2e_bf16)
    ("baseline full run, one free core, projected, bf16", "projection_bf16.baseline_full_free_core_s", "<=", 3600.0,
     "as above, from the e2e_bf16 section's tcp_vel run"),
    ("the same, every evaluation decision in contact, bf16", "projection_bf16.baseline_full_free_core_s_eval_in_contact",
     "<=", 3600.0, "as above, bf16"),
    ("12-run comparison, 2 jobs, projected, bf16", "projection_bf16.comparison_12_runs_2_jobs_s", "<=", 18000.0,
     "as above, bf16 baseline runs (PA-RL's from the fp32 e2e section: its runs are collection-bound)"),
    ("2-job multirun vs one job (joblib, 2 cores)", "multirun.two_job_speedup", ">=", 1.6,
     "2 x wall(one tcp_vel smoke job) / wall(two such jobs through hydra/launcher=local2)"),
]


def baseline_projection(figs: dict, ctx: dict, baseline: dict, section: str = "e2e", case: str = "train",
                        prefix: str = "projection.") -> None:
    """Wall clock of one full equal-time baseline run and of the 12-run comparison, from the
    tcp_vel end-to-end run's measured costs: per decision (collection, replay extension, loop
    bookkeeping inside the loop), per gradient step (update, replay sampling), per evaluation
    decision and per checkpoint, times the counts of the full protocol (`baseline`: decisions,
    warm-up, evaluations, episodes, the 1,250-decision timeout as episode length: an upper bound),
    plus the run's one-off setup and teardown once (one_off_s). "free core" scales the wall-clock
    costs by the run's CPU time over its wall time (the time the process really had a core).
    vices's updates are scaled by the sac section's 27/9 over 15/3 update rate."""
    t = ctx.get(section, {}).get("tcp_vel")
    if not t or not baseline or t.get("updates", 0) == 0 or t.get("eval_physics_steps", 0) == 0:
        return
    sec, d, u = t["seconds"], t["decisions"], t["updates"]
    wall = figs[f"{section}.tcp_vel.wall_s"]
    once = one_off_s(t)
    other = wall - once - sum(sec.get(k, 0.0) for k in ("collect", "update", "rb_sample", "rb_extend", "eval",
                                                        "checkpoint"))
    per_decision = (sec.get("collect", 0.0) + sec.get("rb_extend", 0.0) + max(other, 0.0)) / d
    per_update = (sec.get("update", 0.0) + sec.get("rb_sample", 0.0)) / u
    per_eval_decision = sec["eval"] / (t["eval_physics_steps"] / baseline["decision_steps"])
    per_checkpoint = sec.get("checkpoint", 0.0) / max(t["calls"].get("checkpoint", 1), 1)
    D, W = baseline["decisions"], baseline["warmup_decisions"]
    E = baseline["evals"] * baseline["episodes_per_eval"] * baseline["episode_decisions_max"]
    cpu_frac = min(1.0, t["cpu_s"] / wall)
    parts = {"collect": D * per_decision, "update": (D - W) * per_update, "eval": E * per_eval_decision,
             "checkpoint": baseline["evals"] * per_checkpoint, "setup": once}
    total = sum(parts.values())
    figs[prefix + "baseline_full_wall_s"] = total
    figs[prefix + "baseline_full_free_core_s"] = total * cpu_frac
    contact = figs.get(f"{section}.tcp_vel.eval_decision_in_contact_s")
    if contact is not None:   # every evaluation decision pressing on the block: the upper bound
        figs[prefix + "baseline_full_free_core_s_eval_in_contact"] = (total - parts["eval"] + E * contact) * cpu_frac
    for k, v in parts.items():
        figs[prefix + f"baseline_full.share.{k}"] = v / total
    rate_ratio = 1.0
    if f"sac.vices.{case}_updates_per_s" in figs and f"sac.tcp_vel.{case}_updates_per_s" in figs:
        rate_ratio = figs[f"sac.tcp_vel.{case}_updates_per_s"] / figs[f"sac.vices.{case}_updates_per_s"]
    vices = total + parts["update"] * (rate_ratio - 1.0)
    ctx[prefix + "baseline"] = {**baseline, "per_decision_s": per_decision, "per_update_s": per_update,
                                  "per_eval_decision_s": per_eval_decision, "per_checkpoint_s": per_checkpoint,
                                  "per_eval_decision_in_contact_s": contact,
                                  "cpu_over_wall": cpu_frac, "vices_update_cost_ratio": rate_ratio}
    apf = figs.get("projection.apf_5e6_wall_s_paper_eval", figs.get("projection.apf_5e6_wall_s"))
    if apf is None:
        return
    # tcp_vel, tcp_pose (15/3), vices (27/9), apf; 3 seeds each; free-core costs. Two jobs on two
    # free cores: half the sum (never less than the longest run); "_measured_speedup": divided by
    # the multirun section's 2-job speedup instead of 2 (meaningful on an otherwise idle machine only).
    runs = [r * cpu_frac for r in [total] * 6 + [vices] * 3 + [apf] * 3]
    figs[prefix + "comparison_12_runs_2_jobs_s"] = max(sum(runs) / 2.0, max(runs))
    if "multirun.two_job_speedup" in figs:
        speedup = figs["multirun.two_job_speedup"]
        figs[prefix + "comparison_12_runs_2_jobs_measured_speedup_s"] = max(sum(runs) / speedup, max(runs))
        ctx[prefix + "baseline"]["comparison_two_job_speedup_measured"] = speedup


def one_off_s(run: dict) -> float:
    """Seconds of an e2e run outside the loop's blocks (building env, learner and collector before
    the first; summary and shutdown after the last): paid once per run whatever its length, so the
    projections add them once instead of spreading them over decisions or physics steps."""
    return run.get("setup_s", 0.0) + run.get("teardown_s", 0.0)


def add_projections(figs: dict, ctx: dict, paper: dict | None, baseline: dict | None = None) -> None:
    k = "e2e.apf.physics_steps_per_s"
    if k in figs:
        apf_projection(figs, ctx, paper)
    from parl_bench.training import E2E_VARIANTS
    for section, v in E2E_VARIANTS.items():   # the 12-run figure needs the apf projection too
        baseline_projection(figs, ctx, baseline, section, v["case"], v["prefix"])


def apf_projection(figs: dict, ctx: dict, paper: dict | None) -> None:
    """Wall clock of a 5e6-physics-step APF run from the e2e section's apf run, and with the
    paper's evaluation protocol at the measured evaluation rate and episode length; the run's
    one-off setup and teardown (one_off_s) counted once."""
    a = ctx.get("e2e", {}).get("apf") or {}
    once = one_off_s(a)
    wall = figs["e2e.apf.wall_s"]
    steps_s = APF_FULL_BUDGET / figs["e2e.apf.physics_steps_per_s"]   # the bench run's rate, one-off time in
    figs["projection.apf_5e6_wall_s"] = steps_s * (wall - once) / wall + once
    if a and paper and a["evals"] > 0:
        # Training part at the measured rate without evaluations, plus the paper's evaluation
        # protocol at the measured evaluation rate and episode length.
        wall_noeval = wall * (1.0 - figs["e2e.apf.share.eval"]) - once
        train_rate = a["physics_steps"] / wall_noeval
        ep_len = a["eval_physics_steps"] / a["evals"]   # one episode per bench evaluation
        eval_steps = paper["evals"] * paper["episodes_per_eval"] * ep_len
        figs["projection.apf_5e6_wall_s_paper_eval"] = (APF_FULL_BUDGET / train_rate + once
                                                        + eval_steps / figs["e2e.apf.eval_physics_steps_per_s"])
        ctx["projection"] = {"paper_evals": paper["evals"], "paper_episodes_per_eval": paper["episodes_per_eval"],
                             "eval_episode_physics_steps_measured": ep_len,
                             "paper_eval_physics_steps": eval_steps}


def evaluate_targets(figs: dict) -> list[dict]:
    out = []
    for label, key, op, thr, what in TARGETS:
        v = figs.get(key)
        ok = None if v is None else (v >= thr if op == ">=" else v <= thr)
        out.append({"target": label, "figure": key, "value": v, "op": op, "threshold": thr, "pass": ok,
                    "definition": what})
    return out


def unit_of(key: str) -> tuple[str, float]:
    """(unit, multiplier) of a figure, from its key: `.share.` a percentage; `_per_s`/`_per_cpu_s`/
    `_in_loop`/`_steady` a rate; `_mib` MiB; `_over_`, `speedup` and the `_min` of ratios a ratio
    (x); a `_s` word (`wall_s`, `free_core_s_eval_in_contact`, `in_contact_s`) seconds. Anything
    else is "?" (tests/test_bench.py checks that no figure the bench writes gets it)."""
    last = key.rsplit(".", 1)[-1]
    if ".share." in key:
        return "%", 100.0
    if re.search(r"_per_(cpu_)?s$|_in_loop$|_steady$", last):
        return "1/s" + (" (cpu)" if last.endswith("_per_cpu_s") else ""), 1.0
    if last.endswith("_mib"):
        return "MiB", 1.0
    if "_over_" in last or "speedup" in last:
        return "x", 1.0
    if re.search(r"(^|_)s(_|$)", last):
        return "s", 1.0
    return "?", 1.0


def target_status(t: dict) -> str:
    """`met`, `below target` (a >= target missed), `above target` (a <= target missed) or `n/a`."""
    if t["pass"] is None:
        return "n/a"
    if t["pass"]:
        return "met"
    return "below target" if t["op"] == ">=" else "above target"


def fmt(v: float) -> str:
    if v is None or not math.isfinite(v):
        return str(v)
    a = abs(v)
    if a >= 1e5:
        return f"{v:,.0f}"
    if a >= 100:
        return f"{v:.1f}"
    if a >= 1:
        return f"{v:.3f}"
    return f"{v:.4f}"


def table(figs: dict, targets: list[dict], meta: dict) -> str:
    lines = [f"parl bench ({'quick' if meta['quick'] else 'full'}) {meta['timestamp']}  "
             f"torch threads {meta['torch_num_threads']}  cpus {meta['cpu_count']}  "
             f"load avg {meta['loadavg_start'][0]:.2f} -> {meta['loadavg_end'][0]:.2f}",
             "all ratios: median over interleaved rounds of the same run; rates are wall-clock unless marked (cpu)"]
    section = None
    w = max(len(k) for k in figs) if figs else 10
    for k in figs:
        s = k.split(".")[0]
        if s != section:
            lines.append("")
            lines.append(f"[{s}]")
            section = s
        unit, mul = unit_of(k)
        lines.append(f"  {k:<{w}}  {fmt(figs[k] * mul):>14}  {unit}")
    lines.append("")
    lines.append("[targets] (informational, not asserted: the figure, then the target)")
    for t in targets:
        unit = unit_of(t["figure"])[0]
        unit = "" if unit == "x" else f" {unit}"
        val = "-" if t["value"] is None else fmt(t["value"]) + unit
        lines.append(f"  {target_status(t):<12}  {t['target']:<52} {val:>14} (target {t['op']} {t['threshold']:g}{unit})")
    return "\n".join(lines)


def write_json(out_dir: Path, doc: dict) -> Path:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / f"bench_{doc['meta']['timestamp']}.json"
    text = json.dumps(doc, indent=2, default=_default, allow_nan=True)
    path.write_text(text)
    tmp = out_dir / "latest.json.tmp"
    tmp.write_text(text)
    os.replace(tmp, out_dir / "latest.json")
    return path


def _default(o):
    if hasattr(o, "tolist"):
        return o.tolist()
    if isinstance(o, tuple):
        return list(o)
    return str(o)
