"""The held-out comparison page: success, motion per phase and the attribution of differences, from
runs evaluated by parl.replay.heldout.

    python -m parl.report.heldout RUNS... --out DIR [--reference RUNS...]

RUNS: run dirs or sweep dirs (or their snapshots) with heldout.json and heldout.csv. --reference:
runs without a held-out evaluation (an earlier sweep) whose training-time, selection-free figures
enter the attribution table where a held-out figure is missing on one side (the table says which
figure each row uses). Writes DIR/README.md (the page), DIR/heldout.png and DIR/runs.csv (one row
per run: every figure the page aggregates), all from the files alone: no simulator, no torch.

Groups are conditions (parl.report.conditions): an interface as configured, or with one of the
comparison's factors changed. Every across-seed estimate is a mean over seeds with a stratified
bootstrap 95 % CI (parl.report.statistics.Bootstrap); with fewer than 4 seeds the IQM is the mean.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from rliable import metrics as rlm

from parl.evaluation.phases import sliding_landing_speed
from parl.report.conditions import condition
from parl.report.load import ReportError, find_run_dirs, label, method_sort_key
from parl.report.statistics import PA_RL, Bootstrap

# Held-out episode columns of the selected pick, averaged per run (NaN phases skipped): column,
# label, scale. The landing's (where the task's phases have a touch), each phase's (phase_columns),
# then the episode's.
TOUCH_COLUMNS = (("touch_speed", "touch speed (mm/s)", 1000.0),
                 ("touch_vertical_speed", "touch, vertical (mm/s)", 1000.0),
                 ("touch_horizontal_speed", "touch, horizontal (mm/s)", 1000.0),
                 ("first_contact_peak_force", "peak force in 50 ms after touch (N)", 1.0))
EPISODE_COLUMNS = (("peak_force", "peak force, episode (N)", 1.0),
                   ("torque_variation", "D_tau (N m)", 1.0),
                   ("rms_acceleration", "A_RMS (m/s²)", 1.0),
                   ("path_length", "path length (m)", 1.0))
# The paper's task: its claims and the contact model's landing band (LANDING_BAND) are about it.
PAPER_TASK = "peg_in_hole"
# Friction of the peg on the block (both contact classes, parl.tasks.peg_in_hole.scene): a
# landing's peak follows v_n + mu v_t (parl.replay.validation's sliding landing).
PEG_BLOCK_FRICTION = 0.3
# (A, B, what the difference A - B isolates); a condition not run yet leaves its row "not run".
ATTRIBUTION = (("apf", "vices+bounded reference", "the field, both under PA-RL's bounded reference"),
               ("vices+bounded reference", "vices", "the bounded reference, on VICES"),
               ("apf", "apf+workspace only", "the bounded reference, on PA-RL"),
               ("tcp_pose+bounded reference", "tcp_pose", "the bounded reference, on TCP-Pose"),
               ("apf", "apf+terminal success", "the success reading (absorbing - terminal), on PA-RL"),
               ("vices", "vices+terminal success", "the success reading (absorbing - terminal), on VICES"),
               ("apf+terminal success", "vices+terminal success",
                "the field against VICES, both with terminal success (the paper's reading)"),
               ("apf", "apf+lr 0.0015", "the learner values (paper's lr 5e-4 - the search's 1.5e-3), on PA-RL"),
               ("tcp_vel", "tcp_vel+lr 0.0001", "the learner values (paper's lr 3e-4 - the search's 1e-4), on TCP-Vel"),
               ("tcp_pose", "tcp_pose+lr 0.0001", "the learner values (paper's lr 3e-4 - the search's 1e-4), on TCP-Pose"))
# The first-contact peak per unit touch speed that a landing on the contact's critically damped
# spring predicts, 2 m_c d / (tc dmax) for the frictionless and the sticking effective mass m_c:
# 13.8-22.7 N at 30 mm/s (docs/design.md, "Physical check"), linear in the speed.
LANDING_BAND = (13.8 / 0.03, 22.7 / 0.03)
ATTRIBUTION_FIGURES = (("success", "success", "{:+.1%}"), ("peak_force", "peak force (N)", "{:+.2f}"),
                       ("rms_acceleration", "A_RMS (m/s²)", "{:+.3f}"), ("touch_speed", "touch speed (mm/s)", "{:+.1f}"))


def _mean(x) -> float:
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    return float(x.mean()) if x.size else math.nan


def identity(run_dir: Path) -> dict:
    """The run's name, condition, seed and task (from its config.yaml)."""
    import yaml

    config = yaml.safe_load((run_dir / "config.yaml").read_text())
    # a config naming no task is peg-in-hole's (parl.tasks.registry.DEFAULT_TASK, a layer above)
    task = ((config.get("env") or {}).get("task") or {}).get("name") or PAPER_TASK
    return {"run": run_dir.name, "condition": condition(config), "seed": int(config["seed"]), "task": task}


def phase_columns(phases) -> list[tuple[str, str, float]]:
    """Each phase's duration, and the peak force of each phase after the first (a task's first
    phase runs until its first contact)."""
    phases = list(phases)
    return ([(f"{p}_duration", f"{p} (s)", 1.0) for p in phases]
            + [(f"{p}_peak_force", f"peak force, {p} (N)", 1.0) for p in phases[1:]])


def episode_columns(phases) -> list[tuple[str, str, float]]:
    return [*TOUCH_COLUMNS, *phase_columns(phases), *EPISODE_COLUMNS]


def run_phases(heldout_json: dict, episodes: pd.DataFrame) -> dict[str, str]:
    """The run's phases, name -> what it is: heldout.json's (parl.replay.heldout records the
    task's), else read off heldout.csv's <phase>_duration columns (no description)."""
    recorded = heldout_json.get("protocol", {}).get("phases")
    if recorded is not None:
        return dict(recorded)
    return {c[:-len("_duration")]: "" for c in episodes.columns if c.endswith("_duration")}


def landing_speed(episodes: pd.DataFrame) -> tuple[pd.Series, str]:
    """The speed a landing's peak follows, per episode, and what it is: v_n + mu v_t where the
    episodes have the touch velocity's parts (on the flat top: vertical and horizontal), else the
    touch speed's magnitude (older evaluations)."""
    if "touch_vertical_speed" in episodes and episodes["touch_vertical_speed"].notna().any():
        return (sliding_landing_speed(episodes["touch_vertical_speed"], episodes["touch_horizontal_speed"],
                                      PEG_BLOCK_FRICTION), "v_n + mu v_t")
    return episodes["touch_speed"], "|v|"


def selected_episodes(run_dir: Path) -> pd.DataFrame:
    """The held-out episode rows (heldout.csv) of the run's selected pick."""
    rows = pd.read_csv(run_dir / "heldout.csv")
    return rows[rows["pick"] == "selected"]


def run_row(run_dir: Path) -> dict:
    """One run's figures: held-out (selected, earliest, last picks), training-time selection-free,
    per-phase means of the selected pick's held-out episodes."""
    row = identity(run_dir)
    ev = pd.read_csv(run_dir / "eval.csv")
    per_eval = ev.groupby("physics_step")["success"].mean().sort_index()
    row.update(train_best=float(per_eval.max()), train_last=float(per_eval.iloc[-1]),
               train_last8=float(per_eval.iloc[-8:].mean()))
    hj = run_dir / "heldout.json"
    if not hj.is_file():
        row["heldout"] = False
        return row
    h = json.loads(hj.read_text())
    row["heldout"] = True
    row["heldout_episodes"] = h["protocol"]["seed_stop"] - h["protocol"]["seed_first"]
    for pick, fig in h["picks"].items():
        row[f"heldout_{pick}"] = fig["success_rate"]
        row[f"{pick}_step"] = fig["physics_step"]
    row["train_selected"] = h["picks"]["selected"]["training_time_success"]
    for limit, v in h["picks"]["selected"]["success_by_time_limit"].items():
        row[f"success_within_{float(limit):g}s"] = v
    sel = selected_episodes(run_dir)
    phases = run_phases(h, sel)
    row["phases"] = json.dumps(phases)
    for col, _, scale in episode_columns(phases):
        row[col] = _mean(sel[col]) * scale if col in sel else math.nan
    row["completion_time"] = _mean(sel["completion_time"])
    # the landing's peak per unit landing speed (N s/m), per episode with a touch (LANDING_BAND)
    if "touch_speed" in sel:
        v, row["landing_speed"] = landing_speed(sel)
        moving = v > 0
        row["landing_ratio"] = _mean(sel["first_contact_peak_force"][moving] / v[moving])
    # the tool starts in free space, so a touch on the first tick is a fault of the record (held-out
    # evaluations before the contact channel took the touch from the F/T reading, which reads the
    # tool's inertia under a hard start; parl.replay.heldout evaluates those again)
    row["touch_at_start"] = int((sel["touch_time"] == 0).sum()) if "touch_time" in sel else 0
    row["selected_episodes"] = len(sel)
    return row


def finished(run_dir: Path) -> bool:
    s = run_dir / "summary.json"
    return s.is_file() and bool(json.loads(s.read_text()).get("finished"))


def finished_dirs(paths) -> list[Path]:
    """Every finished run dir under paths (an unfinished run's figures are not its result)."""
    return [d for d in find_run_dirs(paths) if finished(d)]


def load_rows(paths) -> pd.DataFrame:
    """run_row of every finished run under paths."""
    dirs = finished_dirs(paths)
    if not dirs:
        raise ReportError("no finished run dir under " + " ".join(map(str, paths)))
    return one_task(pd.DataFrame([run_row(d) for d in dirs]))


def one_task(df: pd.DataFrame) -> pd.DataFrame:
    """df, if its runs are all of one task (a page compares methods on one task); ReportError else."""
    tasks = sorted(set(df["task"]))
    if len(tasks) > 1:
        runs = "; ".join(f"{t}: {', '.join(df.loc[df['task'] == t, 'run'].head(3))}" for t in tasks)
        raise ReportError(f"the runs are of {len(tasks)} tasks ({runs}): a page compares methods on one task, "
                          "give the runs of one")
    return df


def page_phases(df: pd.DataFrame) -> dict[str, str]:
    """The phases of the page's held-out runs, with the first description any run records."""
    out: dict[str, str] = {}
    for text in df.loc[df["heldout"], "phases"].dropna():
        for name, what in json.loads(text).items():
            out[name] = out.get(name) or what
    return out


def load_episodes(paths) -> pd.DataFrame:
    """The selected pick's held-out episode rows of every finished run under paths, with the
    run's condition and seed; empty where no run has them."""
    out = []
    for d in finished_dirs(paths):
        if (d / "heldout.csv").is_file():
            who = identity(d)
            out.append(selected_episodes(d).assign(condition=who["condition"], seed=who["seed"]))
    return pd.concat(out, ignore_index=True) if out else pd.DataFrame()


def landing_figure(ep: pd.DataFrame, band: bool = True) -> Figure | None:
    """First-contact peak force against touch speed, one point per held-out episode, over the
    contact model's band (LANDING_BAND, where `band`: the paper's task); None where no episode
    has a touch."""
    if ep.empty or "touch_speed" not in ep:
        return None
    speed, basis = landing_speed(ep)
    ep = ep.assign(_v=speed)
    ep = ep[(ep["_v"] > 0) & np.isfinite(ep["first_contact_peak_force"])]
    if ep.empty:
        return None
    fig = Figure(figsize=(6.5, 4.2))
    ax = fig.subplots()
    v = np.geomspace(ep["_v"].min() * 0.8, ep["_v"].max() * 1.25, 50)
    if band:
        ax.fill_between(v * 1000, LANDING_BAND[0] * v, LANDING_BAND[1] * v, color="0.6", alpha=0.3,
                        label="contact model, flat top (design.md)")
    for i, c in enumerate(ordered(ep["condition"])):
        g = ep[ep["condition"] == c]
        ax.scatter(g["_v"] * 1000, g["first_contact_peak_force"], s=9, alpha=0.6, color=f"C{i}", label=label(c))
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("touch speed (mm/s)" if basis == "|v|" else
                  f"touch: vertical + {PEG_BLOCK_FRICTION:g} x horizontal speed (mm/s)")
    ax.set_ylabel("peak force in 50 ms after touch (N)")
    ax.set_title("Landing: one point per held-out episode (selected checkpoints)", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def ordered(conditions) -> list[str]:
    return sorted(set(conditions), key=method_sort_key)


def mean_ci(values, bs: Bootstrap) -> tuple[float, float, float]:
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return math.nan, math.nan, math.nan
    if x.size == 1:
        return float(x[0]), math.nan, math.nan
    pt, ci = bs.estimates(x[:, None], lambda s: np.array([s.mean()]))
    return float(pt[0]), float(ci[0][0]), float(ci[1][0])


def diff_ci(a, b, bs: Bootstrap) -> tuple[float, float, float]:
    a, b = (np.asarray(v, dtype=float) for v in (a, b))
    a, b = a[np.isfinite(a)], b[np.isfinite(b)]
    if not a.size or not b.size:
        return math.nan, math.nan, math.nan
    pt, ci = bs.estimates((a[:, None], b[:, None]), lambda x, y: np.array([x.mean() - y.mean()]))
    return float(pt[0]), float(ci[0][0]), float(ci[1][0])


def fmt_ci(v: tuple[float, float, float], f: str = "{:.1%}") -> str:
    if math.isnan(v[0]):
        return "n/a"
    return f.format(v[0]) + ("" if math.isnan(v[1]) else f" [{f.format(v[1])}, {f.format(v[2])}]")


def md_table(head: list[str], rows: list[list[str]]) -> str:
    return "\n".join(["| " + " | ".join(head) + " |", "|" + "---|" * len(head)] + ["| " + " | ".join(r) + " |" for r in rows])


def success_section(df: pd.DataFrame, bs: Bootstrap) -> str:
    rows = []
    for c in ordered(df["condition"]):
        g = df[df["condition"] == c]
        h = g[g["heldout"]]
        seeds = f"{len(h)}/{len(g)}" + (" (reference sweep)" if g.get("reference", pd.Series(False)).all() else "")
        rows.append([label(c), seeds, fmt_ci(mean_ci(h.get("heldout_selected", []), bs)),
                     fmt_ci(mean_ci(h.get("heldout_last", []), bs)), fmt_ci(mean_ci(g["train_last8"], bs)),
                     fmt_ci(mean_ci(g["train_best"], bs)), fmt_ci(mean_ci(h.get("heldout_earliest", []), bs))])
    head = ["condition", "seeds (held-out / all)", "**held-out, selected**", "held-out, last checkpoint",
            "training-time, mean of last 8 evaluations", "training-time, best checkpoint (in-sample)",
            "held-out, earliest tied (sensitivity)"]
    return md_table(head, rows)


def improvement_section(df: pd.DataFrame, bs: Bootstrap) -> str:
    h = df[df["heldout"]]
    x = h.loc[h["condition"] == PA_RL, "heldout_selected"].to_numpy(float) if "heldout_selected" in h else np.array([])
    rows = []
    for c in ordered(h["condition"]):
        if c == PA_RL or not x.size:
            continue
        y = h.loc[h["condition"] == c, "heldout_selected"].to_numpy(float)
        pt, ci = bs.estimates((x[:, None], y[:, None]), rlm.probability_of_improvement)
        rows.append([label(c), f"{float(pt):.2f} [{float(ci[0].ravel()[0]):.2f}, {float(ci[1].ravel()[0]):.2f}]",
                     f"{len(x)} / {len(y)}"])
    if not rows:
        return "_No pair with held-out evaluations on both sides yet._"
    table = md_table(["PA-RL against", "P(PA-RL > other), held-out selected success", "seeds"], rows)
    if any(r[2].endswith(" / 1") for r in rows):
        table += "\n\nA condition of 1 seed so far: its CI spans PA-RL's seeds only."
    return table


def phase_section(df: pd.DataFrame) -> str:
    h = df[df["heldout"]]
    cols = [c for c in episode_columns(page_phases(df)) if c[0] in h and h[c[0]].notna().any()]
    rows = []
    for c in ordered(h["condition"]):
        g = h[h["condition"] == c]
        rows.append([label(c)] + [f"{_mean(g[col]):.3g}" for col, _, _ in cols] + [f"{_mean(g['completion_time']):.3g}"])
    out = md_table(["condition"] + [lab for _, lab, _ in cols] + ["completion time (s, successes)"], rows)
    if "landing_ratio" in h and h["landing_ratio"].notna().any():
        ratios = [f"{label(c)} {_mean(h[h['condition'] == c]['landing_ratio']):.0f}" for c in ordered(h["condition"])]
        sliding = set(h["landing_speed"].dropna()) == {"v_n + mu v_t"}
        per = ("unit v_n + mu v_t (the touch velocity's vertical and horizontal parts, "
               f"mu = {PEG_BLOCK_FRICTION:g})" if sliding else "unit touch speed")
        out += (f"\n\nLanding check: the peak force in the 50 ms after touch per {per}, per episode, is "
                f"{', '.join(ratios)} N s/m")
        if paper_task(df):
            out += (f"; a vertical landing on the contact's spring-damper predicts {LANDING_BAND[0]:.0f}-"
                    f"{LANDING_BAND[1]:.0f} N s/m on the flat top (docs/design.md, \"Physical check\"). A landing "
                    "that slides lands on the peg's bottom edge, and the friction there turns the arm about its "
                    "wrist (parl.replay.validation's sliding landings in 8 directions, predicted from the arm's "
                    "mobility J M^-1 J^T): sliding away from the robot (+x) the peak follows v_n + mu v_t, so per "
                    "its normal speed alone it reads above the band; sliding toward the robot (-x) it falls to "
                    "0.52 x the vertical landing's at the same normal speed, under the band without a contact "
                    "fault. A first touch on the hole's wall (the tip entered within the clearance) has a "
                    "horizontal normal and reads lower still.")
            if not sliding:
                out += (" These evaluations record the touch speed's magnitude only (rerun `python -m "
                        "parl.replay.heldout` for its parts).")
        else:
            out += "."
    for c in ordered(h["condition"]):
        g = h[h["condition"] == c]
        k, n = int(g.get("touch_at_start", pd.Series(0)).sum()), int(g.get("selected_episodes", pd.Series(0)).sum())
        if k:
            out += (f"\n\n**{label(c)}: the touch falls on the first tick in {k} of {n} episodes**, where the tool "
                    "starts in free space, so no contact can exist: its held-out evaluation is older than the contact "
                    "channel and took the touch from the F/T reading, which also reads the tool's inertia under a hard "
                    "start (rerun `python -m parl.replay.heldout` on it). Its touch speed, first-contact peak and "
                    "approach figures, and the attribution cells built on them, are not contact figures.")
    return out


def time_limit_section(df: pd.DataFrame) -> str:
    h = df[df["heldout"]]
    cols = sorted((c for c in h.columns if c.startswith("success_within_")), key=lambda c: float(c[15:-1]))
    rows = [[label(c)] + [f"{_mean(h.loc[h['condition'] == c, k]):.1%}" for k in cols] for c in ordered(h["condition"])]
    return md_table(["condition"] + [k[15:] for k in cols], rows)


def side(df: pd.DataFrame, cond: str, fig: str, heldout: bool) -> np.ndarray:
    g = df[df["condition"] == cond]
    if fig == "success":
        col = "heldout_selected" if heldout else "train_last8"
        g = g[g["heldout"]] if heldout else g
    else:
        col, g = fig, g[g["heldout"]]
    return g[col].to_numpy(float) if col in g else np.array([])


def attribution_section(df: pd.DataFrame, bs: Bootstrap) -> str:
    rows = []
    for a, b, what in ATTRIBUTION:
        have = [c for c in (a, b) if (df["condition"] == c).any()]
        if len(have) < 2:
            rows.append([what, f"{label(a)} - {label(b)}", "not run yet: " + ", ".join(label(c) for c in (a, b) if c not in have)]
                        + [""] * len(ATTRIBUTION_FIGURES))
            continue
        both_held = all(df.loc[df["condition"] == c, "heldout"].any() for c in (a, b))
        cells = []
        for fig, _, f in ATTRIBUTION_FIGURES:
            if fig != "success" and not both_held:
                cells.append("n/a")
                continue
            cells.append(fmt_ci(diff_ci(side(df, a, fig, both_held), side(df, b, fig, both_held), bs), f))
        figure = "held-out, selected" if both_held else "training-time, mean of last 8 evaluations"
        single = [label(c) for c in (a, b) if side(df, c, "success", both_held).size == 1]
        if single:   # the bootstrap resamples seeds: a side of one seed adds no spread to the CI
            figure += f"; 1 seed of {' and '.join(single)}: the CI spans the other side's seeds only"
        rows.append([what, f"{label(a)} - {label(b)}", figure] + cells)
    return md_table(["isolates", "difference", "success figure"] + [lab for _, lab, _ in ATTRIBUTION_FIGURES], rows)


# The paper's figures its claims rest on (Sec. Experiments; the abstract for the reductions, which
# are against the best-performing baseline): PA-RL's means +- std, the best baseline's success.
PAPER_PA_RL = {"peak_force": (9.10, 0.45, "N"), "torque_variation": (0.00226, 0.00016, "N m"),
               "rms_acceleration": (0.0599, 0.0016, "m/s²")}
PAPER_BEST_BASELINE_SUCCESS = 0.926
PAPER_REDUCTION = {"torque_variation": 0.554, "rms_acceleration": 0.708}
CLAIM_FIGURES = (("peak_force", "peak force (N)", "{:+.2f}"), ("torque_variation", "D_tau (N m)", "{:+.4f}"),
                 ("rms_acceleration", "A_RMS (m/s²)", "{:+.3f}"), ("path_length", "path length (m)", "{:+.4f}"))


def sustain_claim(h: pd.DataFrame, bs: Bootstrap) -> str:
    """The paper's "baselines reach high success at individual checkpoints but do not sustain it",
    read as the held-out success lost from the selected to the last checkpoint, per condition (a
    paired difference: both picks of a seed are evaluated on the same held-out episodes)."""
    drop = h["heldout_selected"] - h["heldout_last"]
    drops = "; ".join(f"{label(c)} {fmt_ci(mean_ci(drop[h['condition'] == c], bs), '{:+.1%}')}"
                      for c in ordered(h["condition"]))
    return ("- *The baselines reach high success at individual checkpoints but do not sustain it*: held-out "
            f"success of the selected minus the last checkpoint, per condition: {drops}.")


def claims_section(df: pd.DataFrame, bs: Bootstrap) -> str:
    """The paper's claims (Sec. Experiments) against the held-out figures, one line each."""
    h = df[df["heldout"]]
    pa = h[h["condition"] == PA_RL]
    base = [c for c in ("tcp_vel", "tcp_pose", "vices") if (h["condition"] == c).any()]
    lines = []
    if pa.empty:
        return "_PA-RL has no held-out evaluation yet._"
    s = mean_ci(pa["heldout_selected"], bs)
    full = int((pa["heldout_selected"] >= 1.0).sum())
    lines.append(f"- *PA-RL reaches 100 % success*: held-out success of its selected checkpoints {fmt_ci(s)}; "
                 f"{full} of {len(pa)} seeds at 100 % on their {int(pa['heldout_episodes'].min())} held-out episodes.")
    mine = "; ".join(f"{k.replace('_', ' ')} {fmt_ci(mean_ci(pa[k], bs), '{:.3g}')} (paper {m:g} ± {sd:g} {u})"
                     for k, (m, sd, u) in PAPER_PA_RL.items())
    lines.append(f"- *PA-RL's motion figures*, held-out here against the paper's: {mine}.")
    if not base:
        lines.append(f"- *The best baseline reaches {PAPER_BEST_BASELINE_SUCCESS:.1%}; the baselines do not sustain "
                     "their best checkpoints*: no baseline has a held-out evaluation yet.")
    else:
        best = max(base, key=lambda b: _mean(h[h["condition"] == b]["heldout_selected"]))
        g = h[h["condition"] == best]
        lines.append(f"- *The best baseline reaches {PAPER_BEST_BASELINE_SUCCESS:.1%}*: the best here by held-out "
                     f"selected success is {label(best)}, {fmt_ci(mean_ci(g['heldout_selected'], bs))}.")
    lines.append(sustain_claim(h, bs))
    for b in base:
        g = h[h["condition"] == b]
        d = diff_ci(pa["heldout_selected"], g["heldout_selected"], bs)
        sus = diff_ci(pa["heldout_last"], g["heldout_last"], bs)
        lines.append(f"- *PA-RL beats {label(b)} on success*: held-out selected {fmt_ci(d, '{:+.1%}')}, "
                     f"last checkpoint {fmt_ci(sus, '{:+.1%}')} (PA-RL - {label(b)}).")
        for fig, lab, f in CLAIM_FIGURES:
            rel = ""
            if fig in PAPER_REDUCTION and _mean(g[fig]) > 0:
                rel = (f"; relative {_mean(pa[fig]) / _mean(g[fig]) - 1:+.1%} "
                       f"(paper, against the best baseline: {-PAPER_REDUCTION[fig]:+.1%})")
            lines.append(f"  - {lab}: {fmt_ci(diff_ci(pa[fig], g[fig], bs), f)}{rel}")
    return "\n".join(lines)


def figure(df: pd.DataFrame, bs: Bootstrap) -> Figure:
    fig = Figure(figsize=(11, 4))
    ax, ax2 = fig.subplots(1, 2)
    h = df[df["heldout"]]
    conds = ordered(h["condition"])
    for i, c in enumerate(conds):
        g = h[h["condition"] == c]
        for j, (col, mk) in enumerate((("heldout_selected", "o"), ("heldout_last", "s"), ("train_best", "^"))):
            m, lo, hi = mean_ci(g[col], bs)
            err = None if math.isnan(lo) else [[m - lo], [hi - m]]
            ax.errorbar(i + (j - 1) * 0.2, m, yerr=err, fmt=mk, capsize=3, color=f"C{j}",
                        label=["held-out, selected", "held-out, last", "training-time best (in-sample)"][j] if i == 0 else None)
    ax.set_xticks(range(len(conds)), [label(c) for c in conds], rotation=30, ha="right", fontsize=8)
    ax.set_ylim(-0.05, 1.05)
    ax.set_ylabel("success rate (mean over seeds, 95 % CI)")
    ax.legend(fontsize=7)
    cols = sorted((c for c in h.columns if c.startswith("success_within_")), key=lambda c: float(c[15:-1]))
    limits = [float(c[15:-1]) for c in cols]
    for i, c in enumerate(conds):
        g = h[h["condition"] == c]
        ax2.plot(limits, [_mean(g[k]) for k in cols], marker="o", label=label(c))
    ax2.set_xlabel("time limit (s)")
    ax2.set_ylabel("held-out success within the limit")
    ax2.set_ylim(-0.05, 1.05)
    ax2.legend(fontsize=7)
    fig.tight_layout()
    return fig


def paper_task(df: pd.DataFrame) -> bool:
    return set(df["task"]) == {PAPER_TASK}


def phases_sentence(df: pd.DataFrame) -> str:
    phases = page_phases(df)
    if not phases:
        return "The task defines no phases (parl.tasks.base.Task.phases): the figures are the episode's."
    listed = "; ".join(f"{name}{': ' + what if what else ''}" for name, what in phases.items())
    return (f"Phases (the task's, parl.evaluation.phases): {listed}. The first contact is MuJoCo's contact force on "
            "the tool above 1 N, not the F/T reading, which also reads the tool's inertia. Means over episodes, "
            "then over seeds.")


def page(df: pd.DataFrame, bs: Bootstrap, cpu: str | None = None, landing: bool = False) -> str:
    n = df.groupby("condition").size()
    runs = ", ".join(f"{label(c)} {n[c]}" for c in ordered(df["condition"]))
    eps = sorted({int(e) for e in df.loc[df["heldout"], "heldout_episodes"]})
    episodes = " or ".join(map(str, eps))
    parts = [
        "# Held-out comparison",
        "",
        f"Built by `python -m parl.report.heldout` from the committed runs ({runs} seeds). Each run's checkpoint "
        f"is selected on its training-time evaluations and then evaluated on {episodes} held-out episodes "
        "(the evaluation grid, more trials per cell) whose estimate-error and noise draws come from seeds no "
        "training-time evaluation used (parl.replay.heldout). Estimates are means over seeds with 95 % "
        "stratified-bootstrap CIs.",
        "",
        "![held-out success](heldout.png)",
        "",
        "## Success",
        "", success_section(df, bs), "",
        "## Probability of improvement", "", improvement_section(df, bs), "",
        "## Motion per phase (held-out episodes of the selected checkpoint)",
        "",
        phases_sentence(df),
        "", phase_section(df), "",
        *(["![landing](landing.png)", ""] if landing else []),
        "## Attribution",
        "",
        "Each cell is the difference A - B of the means over seeds with its 95 % CI; a row whose two sides both "
        "have held-out evaluations uses held-out figures, otherwise the training-time mean of the last 8 "
        "evaluations (and no motion figures).",
        "", attribution_section(df, bs), "",
        "## Success by time limit (held-out, selected)",
        "",
        "The 20 s timeout is this project's reading; an episode ends at its success, so the success within a "
        "shorter limit is read off the same episodes.",
        "", time_limit_section(df), "",
    ]
    if paper_task(df):
        parts += ["## The paper's claims", "", claims_section(df, bs), ""]
    else:
        parts[0] = f"# Held-out comparison: {sorted(set(df['task']))[0]}"
    if cpu:
        parts += [f"Runs trained on: {cpu}.", ""]
    return "\n".join(parts)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m parl.report.heldout", description=__doc__.split("\n\n")[0])
    p.add_argument("paths", nargs="+", help="run dirs or sweep dirs with heldout.json")
    p.add_argument("--reference", nargs="*", default=[], help="runs without held-out evaluation (training-time figures only)")
    p.add_argument("--out", required=True, help="output directory for README.md, heldout.png, runs.csv")
    p.add_argument("--cpu", default=None, help="the CPU the runs trained on, recorded on the page")
    p.add_argument("--reps", type=int, default=Bootstrap.reps, help=f"bootstrap replications (default {Bootstrap.reps})")
    args = p.parse_args(argv)
    try:
        df = load_rows(args.paths)
        if args.reference:
            ref = load_rows(args.reference)
            ref = ref[~ref["condition"].isin(set(df["condition"]))].assign(reference=True)
            df = one_task(pd.concat([df.assign(reference=False), ref], ignore_index=True))
    except (ReportError, FileNotFoundError, KeyError, ValueError) as e:
        print(f"parl.report.heldout: {e}", file=sys.stderr)
        return 2
    if not df["heldout"].any():
        print("parl.report.heldout: no run has a heldout.json (run python -m parl.replay.heldout first)", file=sys.stderr)
        return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    bs = Bootstrap(reps=args.reps)
    df.sort_values(["condition", "seed"]).to_csv(out / "runs.csv", index=False)
    figure(df, bs).savefig(out / "heldout.png", dpi=110)
    landing = landing_figure(load_episodes(args.paths), band=paper_task(df))
    if landing is not None:
        landing.savefig(out / "landing.png", dpi=110)
    (out / "README.md").write_text(page(df, bs, args.cpu, landing=landing is not None))
    print(f"parl.report.heldout: {len(df)} runs, {df['condition'].nunique()} conditions -> {out / 'README.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
