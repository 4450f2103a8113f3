"""The held-out comparison page: success, motion per phase and the attribution of differences, from
runs evaluated by parl.replay.heldout.

    python -m parl.report.heldout RUNS... --out DIR [--reference RUNS...]

RUNS: run dirs or sweep dirs (or their snapshots) with heldout.json and heldout.csv. --reference:
runs without a held-out evaluation (an earlier sweep) whose training-time, selection-free figures
enter the attribution table where a held-out figure is missing on one side (the table says which
figure each row uses). Writes DIR/README.md (the page), DIR/heldout.png and DIR/runs.csv (one row
per run: every figure the page aggregates), all from the files alone: no simulator, no torch.

Groups are conditions (parl.report.conditions): an interface as configured, or with one of the
comparison's factors changed. Every across-seed estimate is a mean over seeds with a two-level
bootstrap 95 % interval (the seeds resampled, then each resampled seed's episodes:
parl.report.statistics.SeedEpisodes); each difference the page reads a claim from also has its
permutation p over the seeds, the smallest p its seeds allow, the difference detectable at 80 %
power and a label (established, suggestive, open: parl.report.statistics.evidence_label). The
probability of improvement keeps rliable's seed-level bootstrap. DIR/claims.csv holds every
difference with its statistics.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import yaml
from matplotlib.figure import Figure
from rliable import metrics as rlm

from parl.evaluation.phases import sliding_landing_speed
from parl.report.conditions import condition
from parl.report.load import ReportError, find_run_dirs, label, method_sort_key
from parl.report.statistics import ALPHA, PA_RL, POWER, Bootstrap, Evidence, SeedEpisodes, evidence, interval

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
               ("apf+decided at 62.5 Hz", "vices+bounded reference",
                "the field at one decision rate: PA-RL decided at VICES' 62.5 Hz, both under PA-RL's bounded reference"),
               ("apf", "apf+decided at 62.5 Hz", "the decision rate (2 s - 16 ms), on PA-RL"),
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
                       ("torque_variation", "D_tau (N m)", "{:+.4f}"), ("rms_acceleration", "A_RMS (m/s²)", "{:+.3f}"),
                       ("tau_var_between", "D_tau between decision boundaries (N m)", "{:+.4f}"),
                       ("touch_speed", "touch speed (mm/s)", "{:+.1f}"),
                       ("completion_time", "completion time (s, successes)", "{:+.2f}"))
# Where a seed's success figure comes from (run_episodes' sources): the held-out picks, and the
# training-time evaluations (eval.csv) the selection-free and the in-sample figures average.
SOURCES = {"selected": "held-out, selected", "last": "held-out, last checkpoint", "earliest": "held-out, earliest tied",
           "train_last8": "training-time, mean of last 8 evaluations",
           "train_best": "training-time, best checkpoint (in-sample)",
           "offgrid": "held-out off the grid, selected"}
OFFGRID_FILE = "heldout_offgrid.csv"   # parl.replay.heldout --offgrid: positions the selection never saw
LAST_EVALUATIONS = 8


def _mean(x) -> float:
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    return float(x.mean()) if x.size else math.nan


def identity(run_dir: Path) -> dict:
    """The run's name, condition, seed and task (from its config.yaml)."""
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


def per_evaluation_success(ev: pd.DataFrame) -> pd.Series:
    """eval.csv's success rate per training-time evaluation, indexed by its physics step, in order."""
    return ev.groupby("physics_step")["success"].mean().sort_index()


def run_row(run_dir: Path) -> dict:
    """One run's figures: held-out (selected, earliest, last picks), training-time selection-free,
    per-phase means of the selected pick's held-out episodes."""
    row = identity(run_dir)
    ev = pd.read_csv(run_dir / "eval.csv")
    per_eval = per_evaluation_success(ev)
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


def run_episodes(run_dir: Path) -> pd.DataFrame:
    """Every episode a figure of the run rests on, one row each, `source` naming which
    (SOURCES): heldout.csv's rows of each pick, eval.csv's rows of its last 8 evaluations and of
    its best one (the first of the highest success, as run_row's train_best)."""
    ev = pd.read_csv(run_dir / "eval.csv")
    per_eval = per_evaluation_success(ev)
    parts = [ev[ev["physics_step"].isin(per_eval.index[-LAST_EVALUATIONS:])].assign(source="train_last8"),
             ev[ev["physics_step"] == per_eval.idxmax()].assign(source="train_best")]
    if (run_dir / "heldout.json").is_file():
        held = pd.read_csv(run_dir / "heldout.csv")
        parts.append(held.assign(source=held["pick"]))
    if (run_dir / OFFGRID_FILE).is_file():   # the second set: its selected pick's episodes
        off = pd.read_csv(run_dir / OFFGRID_FILE)
        parts.append(off[off["pick"] == "selected"].assign(source="offgrid"))
    who = identity(run_dir)
    return pd.concat(parts, ignore_index=True).assign(run=who["run"], condition=who["condition"], seed=who["seed"])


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


def load_episodes(paths, conditions=None) -> pd.DataFrame:
    """run_episodes of every finished run under paths (of `conditions` only, where given)."""
    out = [run_episodes(d) for d in finished_dirs(paths)]
    ep = pd.concat(out, ignore_index=True) if out else pd.DataFrame(columns=["source", "condition", "seed"])
    return ep if conditions is None else ep[ep["condition"].isin(set(conditions))]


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


SCALES = {col: scale for col, _, scale in TOUCH_COLUMNS}   # every other figure is read as recorded


def seeds(ep: pd.DataFrame, cond: str, source: str, fig: str) -> SeedEpisodes:
    """One condition's figure from its episodes of one source, seed by seed (none where the
    episodes lack the figure); a success is an outcome of known values (0, 1)."""
    g = ep[(ep["condition"] == cond) & (ep["source"] == source)]
    per_seed = [r[fig].to_numpy(float) * SCALES.get(fig, 1.0) for _, r in g.groupby("seed")] if fig in g else []
    return SeedEpisodes.of(f"{cond}|{source}|{fig}", per_seed, support=(0, 1) if fig == "success" else None)


def sustained(ep: pd.DataFrame, cond: str) -> SeedEpisodes:
    """Each seed's held-out success of the selected minus the last checkpoint, per held-out episode
    (both picks are evaluated on the same episode seeds: a paired difference, of values -1, 0, 1)."""
    per_seed = []
    for _, g in ep[ep["condition"] == cond].groupby("seed"):
        # the episodes pair by their seed (older held-out files without one: by their order)
        by_pick = {k: (g[g["source"] == k].set_index("episode_seed") if "episode_seed" in g
                       else g[g["source"] == k].reset_index(drop=True))["success"] for k in ("selected", "last")}
        per_seed.append((by_pick["selected"] - by_pick["last"].reindex(by_pick["selected"].index)).to_numpy(float))
    return SeedEpisodes.of(f"{cond}|selected - last|success", per_seed, support=(-1, 0, 1))


def fmt_p(p: float) -> str:
    return f"{p:.2g}"


def evidence_cells(e: Evidence | None, f: str) -> list[str]:
    """difference, two-level interval, p, seeds, smallest p, detectable difference, label."""
    if e is None:
        return ["n/a"] * 7
    size = f.replace("+", "")
    detectable = (f"none (smallest p {fmt_p(e.smallest_p)} ≥ {ALPHA:g})" if math.isinf(e.detectable)
                  else size.format(e.detectable))
    return [f.format(e.difference), f"[{f.format(e.low)}, {f.format(e.high)}]", fmt_p(e.p),
            " / ".join(map(str, e.seeds)), fmt_p(e.smallest_p), detectable, f"**{e.label}**"]


EVIDENCE_HEAD = ["difference", "two-level 95 % interval", "p", "seeds", "smallest p", f"detectable at {POWER:.0%} power",
                 "label"]


EVIDENCE_KEYS = ("difference", "low", "high", "p", "seeds", "smallest_p", "detectable", "label")


def evidence_record(section: str, what: str, comparison: str, fig: str, e: Evidence | None, paper: str = "") -> dict:
    """One row of claims.csv: every statistic of one difference, unrounded (blank where not run: the
    same columns in every row, so the file's column order does not depend on which row comes first)."""
    values = (None,) * len(EVIDENCE_KEYS) if e is None else (
        e.difference, e.low, e.high, e.p, " / ".join(map(str, e.seeds)), e.smallest_p, e.detectable, e.label)
    stats = dict(zip(EVIDENCE_KEYS, values, strict=True))
    return {"section": section, "what": what, "comparison": comparison, "figure": fig, **stats, "paper": paper}


def fmt_ci(v: tuple[float, float, float], f: str = "{:.1%}") -> str:
    if math.isnan(v[0]):
        return "n/a"
    return f.format(v[0]) + ("" if math.isnan(v[1]) else f" [{f.format(v[1])}, {f.format(v[2])}]")


def md_table(head: list[str], rows: list[list[str]]) -> str:
    return "\n".join(["| " + " | ".join(head) + " |", "|" + "---|" * len(head)] + ["| " + " | ".join(r) + " |" for r in rows])


SUCCESS_COLUMNS = ("selected", "last", "train_last8", "train_best", "earliest")


def success_section(df: pd.DataFrame, ep: pd.DataFrame, bs: Bootstrap) -> str:
    rows = []
    for c in ordered(df["condition"]):
        g = df[df["condition"] == c]
        n_held = int(g["heldout"].sum())
        n_seeds = f"{n_held}/{len(g)}" + (" (reference sweep)" if g.get("reference", pd.Series(False)).all() else "")
        rows.append([label(c), n_seeds] + [fmt_ci(interval(seeds(ep, c, k, "success"), bs)) for k in SUCCESS_COLUMNS])
    head = ["condition", "seeds (held-out / all)"] + [SOURCES[k] for k in SUCCESS_COLUMNS]
    head[2] = f"**{head[2]}**"
    head[-1] += " (sensitivity)"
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


BOUNDARY_FIGURES = (("torque_variation", "D_tau (N m)", "{:.4f}"),
                    ("tau_var_boundary", "at a decision boundary (N m)", "{:.4f}"),
                    ("tau_var_between", "between boundaries (N m)", "{:.4f}"),
                    ("tau_var_boundary_share", "boundary ticks' share of D_tau", "{:.0%}"))


def boundary_section(df: pd.DataFrame, ep: pd.DataFrame, bs: Bootstrap) -> str:
    """D_tau split at each condition's decision boundaries (the first tick of each decision, where
    gains and targets switch; parl.evaluation.metrics.torque_variation_at_decisions), held-out
    episodes of the selected checkpoints: mean over seeds with its two-level interval."""
    sel = ep[ep["source"] == "selected"]
    rows = []
    for c in ordered(df.loc[df["heldout"], "condition"]):
        if "tau_var_between" not in sel or not sel.loc[sel["condition"] == c, "tau_var_between"].notna().any():
            rows.append([label(c)] + ["not evaluated (rerun `python -m parl.replay.heldout`)"] + [""] * (len(BOUNDARY_FIGURES) - 1))
            continue
        rows.append([label(c)] + [fmt_ci(interval(seeds(ep, c, "selected", fig), bs), f) for fig, _, f in BOUNDARY_FIGURES])
    return md_table(["condition"] + [lab for _, lab, _ in BOUNDARY_FIGURES], rows)


# The paper's figures under each reading (parl.evaluation.readings): (heldout.csv column, reading),
# per figure, the headline's reading first (docs/design.md "Metrics": raw force, 1 kHz velocity).
READINGS = {"peak_force": (("peak_force", "raw"), ("peak_force_filtered", "100 Hz low-pass"),
                           ("peak_force_10hz", "10 Hz low-pass"), ("peak_force_after_1s", "raw, after 1 s"),
                           ("peak_force_filtered_after_1s", "100 Hz low-pass, after 1 s"),
                           ("peak_force_10hz_after_1s", "10 Hz low-pass, after 1 s")),
            "rms_acceleration": (("rms_acceleration", "1 kHz velocity"), ("rms_acceleration_100hz", "100 Hz samples"),
                                 ("rms_acceleration_decision", "at the decisions"),
                                 ("rms_acceleration_after_1s", "1 kHz velocity, after 1 s"),
                                 ("rms_acceleration_100hz_after_1s", "100 Hz samples, after 1 s"),
                                 ("rms_acceleration_decision_after_1s", "at the decisions, after 1 s"))}
READING_NAMES = {"peak_force": ("peak force", "N", "{:.2f}"), "rms_acceleration": ("A_RMS", "m/s²", "{:.4f}")}


def seed_mean(ep: pd.DataFrame, cond: str, col: str) -> float:
    """Mean over seeds of each seed's mean over its held-out episodes (selected checkpoint) of
    `col`, NaN-free episodes only (an episode too short for a reading has none); NaN where a seed
    has no value of the column (a record not refreshed yet)."""
    g = ep[(ep["condition"] == cond) & (ep["source"] == "selected")]
    if col not in g:
        return float("nan")
    per_seed = g.groupby("seed")[col].mean()
    return float(per_seed.mean()) if len(per_seed) and per_seed.notna().all() else float("nan")


def readings_table(df: pd.DataFrame, ep: pd.DataFrame) -> dict:
    """{figure: {"rows": [(column, reading, {condition: seed mean})], "conditions": [...]}} over the
    held-out conditions whose episodes have every reading."""
    conds = [c for c in ordered(df.loc[df["heldout"], "condition"])
             if all(not math.isnan(seed_mean(ep, c, col)) for r in READINGS.values() for col, _ in r)]
    return {fig: {"conditions": conds, "rows": [(col, what, {c: seed_mean(ep, c, col) for c in conds})
                                                for col, what in rows]} for fig, rows in READINGS.items()}


def ranking(values: dict[str, float]) -> list[str]:
    return sorted(values, key=lambda c: (values[c], c))


def readings_section(df: pd.DataFrame, ep: pd.DataFrame) -> str:
    """Peak force and A_RMS of each held-out condition under each reading, against the paper's
    PA-RL value; which reading comes closest to it, and whether the order of the conditions
    (lowest first) changes with the reading."""
    table = readings_table(df, ep)
    conds = next(iter(table.values()))["conditions"]
    if not conds:
        return ("_No condition's held-out episodes have the readings yet (refresh a committed record with "
                "`python -m parl.replay.heldout --refresh-record <run>`)._")
    missing = [label(c) for c in ordered(df.loc[df["heldout"], "condition"]) if c not in conds]
    out = []
    for fig, t in table.items():
        name, unit, f = READING_NAMES[fig]
        paper = PAPER_PA_RL[fig][0]
        head = [f"{name} ({unit}), reading"] + [label(c) for c in conds] + ["order, lowest first"]
        rows = [[what] + [f.format(v[c]) for c in conds] + [" < ".join(label(c) for c in ranking(v))]
                for _, what, v in t["rows"]]
        out += [md_table(head, rows), ""]
        sentence = f"The paper's PA-RL {name}: {paper:g} {unit}."
        if PA_RL in conds:
            col, what, v = min(t["rows"], key=lambda r: abs(r[2][PA_RL] - paper))
            sentence += (f" Closest here: {what} ({f.format(v[PA_RL])} {unit}, "
                         f"{v[PA_RL] / paper - 1:+.0%} from it).")
        orders = {tuple(ranking(v)) for _, _, v in t["rows"]}
        sentence += (" The order of the conditions is the same under every reading." if len(orders) == 1 else
                     f" The order of the conditions changes with the reading ({len(orders)} different orders).")
        out += [sentence, ""]
    if missing:
        out += [f"Not evaluated under the readings yet: {', '.join(missing)}.", ""]
    return "\n".join(out).rstrip()


def offgrid_section(df: pd.DataFrame, ep: pd.DataFrame, bs: Bootstrap) -> str:
    """Held-out success of the selected checkpoints on the grid's cells and off them, per condition
    with both sets: each interval two-level, and off - grid with its statistics (the two sets are
    different episodes of the same seeds, compared as two samples of seeds)."""
    held = ordered(df.loc[df["heldout"], "condition"])

    def n_seeds(c: str, source: str) -> int:
        return ep.loc[(ep["condition"] == c) & (ep["source"] == source), "seed"].nunique()

    have = {c for c in held if n_seeds(c, "offgrid") and n_seeds(c, "offgrid") == n_seeds(c, "selected")}
    rows = []
    for c in held:
        if c not in have:
            continue
        grid, off = seeds(ep, c, "selected", "success"), seeds(ep, c, "offgrid", "success")
        rows.append([label(c), str(off.n), fmt_ci(interval(grid, bs)), fmt_ci(interval(off, bs))]
                    + evidence_cells(evidence(off, grid, bs), "{:+.1%}"))
    missing = [label(c) + (f" ({n_seeds(c, 'offgrid')} of {n_seeds(c, 'selected')} seeds so far)"
                           if n_seeds(c, "offgrid") else "") for c in held if c not in have]
    out = (md_table(["condition", "seeds", "grid (selected)", "off the grid (selected)"]
                    + ["off - grid " + h if i == 0 else h for i, h in enumerate(EVIDENCE_HEAD)], rows) if rows else
           "_No condition has the off-grid set of every seed yet (`python -m parl.replay.heldout --offgrid "
           "--from-exports --out <runs> <runs>`)._")
    return out + (f"\n\nNo off-grid set yet: {', '.join(missing)}." if missing else "")


def runs_timeout(paths) -> float | None:
    """The episode timeout (s) the finished runs under paths share (each config.yaml's
    env.task.timeout); None where a config names none or the runs differ."""
    found = set()
    for d in finished_dirs(paths):
        task = (yaml.safe_load((d / "config.yaml").read_text()).get("env") or {}).get("task") or {}
        found.add(task.get("timeout"))
    return float(found.pop()) if len(found) == 1 and None not in found else None


def timeout_sentence(df: pd.DataFrame, timeout: float | None) -> str:
    which = ("The 20 s timeout is this project's reading" if paper_task(df) and timeout in (None, 20.0)
             else f"The task times out at {timeout:g} s" if timeout else "The runs' timeout is their task's")
    return (f"{which}; an episode ends at its success, so the success within a shorter limit is read off the "
            "same episodes.")


def time_limit_section(df: pd.DataFrame, timeout: float | None = None) -> str:
    h = df[df["heldout"]]
    timeout = timeout or math.inf   # a limit past the timeout reads the same as the timeout
    cols = sorted((c for c in h.columns if c.startswith("success_within_") and float(c[15:-1]) <= timeout),
                  key=lambda c: float(c[15:-1]))
    heads = [k[15:] for k in cols]
    if math.isfinite(timeout) and f"{timeout:g}s" not in heads:   # the whole episode: the held-out success
        cols, heads = cols + ["heldout_selected"], heads + [f"{timeout:g}s"]
    rows = [[label(c)] + [f"{_mean(h.loc[h['condition'] == c, k]):.1%}" for k in cols] for c in ordered(h["condition"])]
    return md_table(["condition"] + heads, rows)


def attribution_rows(df: pd.DataFrame, ep: pd.DataFrame, bs: Bootstrap) -> list[tuple[list[str], dict]]:
    """(table cells, claims.csv record) per (attribution row, figure): the difference A - B with its
    statistics; a row whose sides are not both held out compares their training-time success only."""
    rows = []
    for a, b, what in ATTRIBUTION:
        comparison = f"{label(a)} - {label(b)}"
        missing = [label(c) for c in (a, b) if not (df["condition"] == c).any()]
        if missing:
            rows.append(([what, comparison, "not run yet: " + ", ".join(missing)] + [""] * len(EVIDENCE_HEAD),
                         evidence_record("attribution", what, comparison, "", None)))
            continue
        both_held = all(df.loc[df["condition"] == c, "heldout"].any() for c in (a, b))
        source = "selected" if both_held else "train_last8"
        for k, (fig, lab, f) in enumerate(ATTRIBUTION_FIGURES if both_held else ATTRIBUTION_FIGURES[:1]):
            sa, sb = seeds(ep, a, source, fig), seeds(ep, b, source, fig)
            e = evidence(sa, sb, bs)
            name = f"{lab} ({SOURCES[source]})" if fig == "success" else lab
            single = [label(c) for c, x in ((a, sa), (b, sb)) if x.n == 1]
            if single:   # nothing to resample at the seed level: that side's spread is its episodes' only
                name += f"; 1 seed of {' and '.join(single)}: its spread is its episodes' only"
            cells = [what, comparison] if k == 0 else ["", ""]
            rows.append((cells + [name] + evidence_cells(e, f), evidence_record("attribution", what, comparison, fig, e)))
    return rows


def attribution_section(rows: list[tuple[list[str], dict]]) -> str:
    return md_table(["what", "A - B", "figure"] + EVIDENCE_HEAD, [cells for cells, _ in rows])


# The paper's figures its claims rest on (Sec. Experiments; the abstract for the reductions, which
# are against the best-performing baseline): PA-RL's means +- std, the best baseline's success.
PAPER_PA_RL = {"peak_force": (9.10, 0.45, "N"), "torque_variation": (0.00226, 0.00016, "N m"),
               "rms_acceleration": (0.0599, 0.0016, "m/s²")}
PAPER_BEST_BASELINE_SUCCESS = 0.926
PAPER_REDUCTION = {"torque_variation": 0.554, "rms_acceleration": 0.708}
CLAIM_FIGURES = (("peak_force", "peak force (N)", "{:+.2f}"), ("torque_variation", "D_tau (N m)", "{:+.4f}"),
                 ("rms_acceleration", "A_RMS (m/s²)", "{:+.3f}"), ("path_length", "path length (m)", "{:+.4f}"))


def claims_rows(df: pd.DataFrame, ep: pd.DataFrame, bs: Bootstrap) -> list[tuple[list[str], dict]]:
    """(table cells, claims.csv record) per difference a claim of the paper (Sec. Experiments) is read
    from, all on the held-out episodes of the selected checkpoints (the sustain claim: selected
    against last). A figure the paper states is compared as a fixed value."""
    h = df[df["heldout"]]
    base = [c for c in ("tcp_vel", "tcp_pose", "vices") if (h["condition"] == c).any()]
    out = []

    def add(claim: str, comparison: str, fig: str, lab: str, e: Evidence | None, f: str, paper: str) -> None:
        first = not out or out[-1][1]["what"] != claim
        out.append(([claim if first else "", comparison, lab] + evidence_cells(e, f) + [paper],
                    evidence_record("claims", claim, comparison, fig, e, paper)))

    pa_success = seeds(ep, PA_RL, "selected", "success")
    claim = "PA-RL reaches 100 % success"
    add(claim, "PA-RL - 100 %", "success", "success", evidence(pa_success, 1.0, bs), "{:+.1%}", "100 %")
    claim = "PA-RL's motion figures"
    for fig, (m, sd, unit) in PAPER_PA_RL.items():
        lab, f = next((lab, f) for k, lab, f in CLAIM_FIGURES if k == fig)
        add(claim, f"PA-RL - the paper's {m:g} {unit}", fig, lab, evidence(seeds(ep, PA_RL, "selected", fig), m, bs), f,
            f"{m:g} ± {sd:g} {unit}")
    if base:
        best = max(base, key=lambda c: interval(seeds(ep, c, "selected", "success"), bs)[0])
        add(f"The best baseline reaches {PAPER_BEST_BASELINE_SUCCESS:.1%}",
            f"{label(best)} (the best here) - {PAPER_BEST_BASELINE_SUCCESS:.1%}", "success", "success",
            evidence(seeds(ep, best, "selected", "success"), PAPER_BEST_BASELINE_SUCCESS, bs), "{:+.1%}",
            f"{PAPER_BEST_BASELINE_SUCCESS:.1%}")
    claim = "The baselines reach high success at individual checkpoints but do not sustain it"
    for c in ordered(h["condition"]):
        add(claim, f"{label(c)}: selected - last checkpoint", "success", "success (paired per episode)",
            evidence(sustained(ep, c), 0.0, bs), "{:+.1%}", "> 0 for a baseline")
    for b in base:
        claim = f"PA-RL beats {label(b)}"
        for pick in ("selected", "last"):
            add(claim, f"PA-RL - {label(b)}", "success", f"success ({SOURCES[pick]})",
                evidence(seeds(ep, PA_RL, pick, "success"), seeds(ep, b, pick, "success"), bs), "{:+.1%}", "> 0")
        for fig, lab, f in CLAIM_FIGURES:
            sa, sb = seeds(ep, PA_RL, "selected", fig), seeds(ep, b, "selected", fig)
            paper = ""   # the paper states a reduction for PAPER_REDUCTION's figures only
            if fig in PAPER_REDUCTION and sb.n and sb.means().mean() > 0:
                paper = (f"< 0: {-PAPER_REDUCTION[fig]:+.1%} against the best baseline "
                         f"(here {sa.means().mean() / sb.means().mean() - 1:+.1%})")
            add(claim, f"PA-RL - {label(b)}", fig, lab, evidence(sa, sb, bs), f, paper)
    return out


def claims_section(df: pd.DataFrame, ep: pd.DataFrame, rows: list[tuple[list[str], dict]]) -> str:
    pa = df[df["heldout"] & (df["condition"] == PA_RL)]
    if pa.empty:
        return "_PA-RL has no held-out evaluation yet._"
    full = int((pa["heldout_selected"] >= 1.0).sum())
    out = md_table(["claim", "A - B", "figure"] + EVIDENCE_HEAD + ["paper"], [cells for cells, _ in rows])
    out += (f"\n\n{full} of {len(pa)} PA-RL seeds reach 100 % on their {int(pa['heldout_episodes'].min())} held-out "
            "episodes. A figure of the paper is compared as a fixed value (its own spread is not known per seed), "
            "by the sign-flip test of each seed's difference from it.")
    if not any(c in set(df.loc[df["heldout"], "condition"]) for c in ("tcp_vel", "tcp_pose", "vices")):
        out += " No baseline has a held-out evaluation yet."
    return out


def figure(df: pd.DataFrame, ep: pd.DataFrame, bs: Bootstrap) -> Figure:
    fig = Figure(figsize=(11, 4))
    ax, ax2 = fig.subplots(1, 2)
    h = df[df["heldout"]]
    conds = ordered(h["condition"])
    for i, c in enumerate(conds):
        for j, (source, mk) in enumerate((("selected", "o"), ("last", "s"), ("train_best", "^"))):
            m, lo, hi = interval(seeds(ep, c, source, "success"), bs)
            err = None if math.isnan(lo) else [[m - lo], [hi - m]]
            ax.errorbar(i + (j - 1) * 0.2, m, yerr=err, fmt=mk, capsize=3, color=f"C{j}",
                        label=["held-out, selected", "held-out, last", "training-time best (in-sample)"][j] if i == 0 else None)
    ax.set_xticks(range(len(conds)), [label(c) for c in conds], rotation=30, ha="right", fontsize=8)
    ax.set_ylim(-0.05, 1.05)
    ax.set_ylabel("success rate (mean over seeds, two-level 95 % interval)")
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


def page(df: pd.DataFrame, ep: pd.DataFrame, bs: Bootstrap, cpu: str | None = None, landing: bool = False,
         attribution: list | None = None, claims: list | None = None, timeout: float | None = None) -> str:
    """The page. attribution, claims: attribution_rows' and claims_rows' (computed here where not
    given); timeout: the runs' episode timeout, s (runs_timeout; None: the time limits run to 20 s)."""
    attribution = attribution_rows(df, ep, bs) if attribution is None else attribution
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
        "training-time evaluation used (parl.replay.heldout). Estimates are means over seeds with two-level "
        "bootstrap 95 % intervals (the seeds resampled, then each resampled seed's episodes, so episode noise "
        "counts). Each difference a claim rests on also has its permutation p over the seeds, the smallest p "
        "its seeds allow, the difference detectable at 80 % power, and a label: **established** (the interval "
        "excludes 0 and p < 0.05), **suggestive** (one of the two) or **open** (neither); claims.csv has every "
        "figure unrounded.",
        "",
        "![held-out success](heldout.png)",
        "",
        "## Success",
        "", success_section(df, ep, bs), "",
        "## Probability of improvement", "", improvement_section(df, bs), "",
        "## Motion per phase (held-out episodes of the selected checkpoint)",
        "",
        phases_sentence(df),
        "", phase_section(df), "",
        *(["![landing](landing.png)", ""] if landing else []),
        "## Attribution",
        "",
        "Each row is the difference A - B of the means over seeds with its statistics; a row whose two sides both "
        "have held-out evaluations uses held-out figures (D_tau and completion time included), otherwise the "
        "training-time mean of the last 8 evaluations (and no motion figures).",
        "", attribution_section(attribution), "",
        "## D_tau at the decision boundaries (held-out, selected)",
        "",
        "A decision's first tick is where its gains and targets switch: at 62.5 Hz (16 ms) that is 1 tick in 16, "
        "for PA-RL 1 in 2000. The torque change into those ticks against the change into the ticks between "
        "separates what the decision rate does to D_tau from what the action does between decisions.",
        "", boundary_section(df, ep, bs), "",
        "## Positions the selection never saw (held-out, selected)",
        "",
        "The grid set above evaluates fresh noise on the 9 hole offsets the checkpoint was selected on. The "
        "second set draws each episode's hole offset from the task's own randomization range instead "
        "(parl.replay.heldout --offgrid; as many episodes, seeds disjoint from the grid set's and training's). "
        "off - grid compares the two sets as two samples of the same seeds.",
        "", offgrid_section(df, ep, bs), "",
        *(["## The paper's motion figures under each reading (held-out, selected)",
           "",
           "The paper does not say how its force was filtered, at what rate its velocity was sampled, or whether "
           "an episode's first moments count. Each condition's mean over seeds of its held-out episodes under "
           "each reading (parl.evaluation.readings); the headline figures elsewhere on this page are the first "
           "reading of each (raw force, 1 kHz velocity).",
           "", readings_section(df, ep), ""] if paper_task(df) else []),
        "## Success by time limit (held-out, selected)",
        "",
        timeout_sentence(df, timeout), "", time_limit_section(df, timeout), "",
    ]
    if paper_task(df):
        claims = claims_rows(df, ep, bs) if claims is None else claims
        parts += ["## The paper's claims", "", claims_section(df, ep, claims), ""]
    else:
        parts[0] = f"# Held-out comparison: {sorted(set(df['task']))[0]}"
    return "\n".join(parts + cpu_lines(cpu))


def cpu_lines(cpu: str | None) -> list[str]:
    """A page's last lines: the CPU its runs trained on (none where not given)."""
    return [f"Runs trained on: {cpu}.", ""] if cpu else []


def add_page_arguments(p: argparse.ArgumentParser, outputs: str) -> None:
    """A page builder's --out (the directory of `outputs`), --cpu and --reps."""
    p.add_argument("--out", required=True, help=f"output directory for {outputs}")
    p.add_argument("--cpu", default=None, help="the CPU the runs trained on, recorded on the page")
    p.add_argument("--reps", type=int, default=Bootstrap.reps, help=f"bootstrap replications (default {Bootstrap.reps})")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m parl.report.heldout", description=__doc__.split("\n\n")[0])
    p.add_argument("paths", nargs="+", help="run dirs or sweep dirs with heldout.json")
    p.add_argument("--reference", nargs="*", default=[], help="runs without held-out evaluation (training-time figures only)")
    add_page_arguments(p, "README.md, heldout.png, runs.csv")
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
    ep = load_episodes(args.paths)
    if args.reference:   # the reference runs' training-time episodes, for their conditions only
        ref_conditions = set(df.loc[df["reference"], "condition"])
        ep = pd.concat([ep, load_episodes(args.reference, ref_conditions)], ignore_index=True)
    df.sort_values(["condition", "seed"]).to_csv(out / "runs.csv", index=False)
    figure(df, ep, bs).savefig(out / "heldout.png", dpi=110)
    landing = landing_figure(ep[ep["source"] == "selected"], band=paper_task(df))
    if landing is not None:
        landing.savefig(out / "landing.png", dpi=110)
    attribution = attribution_rows(df, ep, bs)
    claims = claims_rows(df, ep, bs) if paper_task(df) else []
    pd.DataFrame([record for _, record in attribution + claims]).to_csv(out / "claims.csv", index=False)
    (out / "README.md").write_text(page(df, ep, bs, args.cpu, landing=landing is not None,
                                        attribution=attribution, claims=claims, timeout=runs_timeout(args.paths)))
    print(f"parl.report.heldout: {len(df)} runs, {df['condition'].nunique()} conditions -> {out / 'README.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
