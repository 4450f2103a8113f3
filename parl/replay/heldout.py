"""Held-out evaluation: a run's selected checkpoint re-evaluated on episodes that no training-time
evaluation saw, so the reported success is not the maximum over the episodes it was picked on.

    python -m parl.replay.heldout <run dir or sweep dir> ... [--trials 5] [--seed 7000000]
    python -m parl.replay.heldout docs/results/confirmatory/runs --from-exports --out DIR

The second form re-evaluates committed run records (config.yaml, eval.csv, summary.json and the
exports below; no checkpoint) and writes DIR/<run name>/heldout.csv and heldout.json: the same
rows as the first form gave, from export_selected/ and export_last/ read as data only
(parl.replay.policies); the earliest pick only where its step is one of those.

For every finished run under the paths it writes, into the run dir:

  heldout.csv           one row per (pick, episode): the grid episode's metrics (as eval.csv), the
                        phase metrics of parl.evaluation.phases, the pick and its checkpoint step;
  heldout.json          the picks (physics step, the training-time figures they were picked on),
                        the protocol (grid, trials, seed range) and the selection-free figures of
                        eval.csv (last evaluation, mean of the last LAST_N evaluations);
  export_selected/, export_last/   policy.pt2 + policy.json of the selected and the last checkpoint
                        (parl.export), so anyone can re-evaluate or replay without retraining.

Picks (all among the evaluations of eval.csv; the weights come from the run's candidates/, which
the training loop writes for every evaluation that ties or beats its best success so far):

* ``selected``: the highest success rate, ties to the lower mean final distance, then the earlier
  step (parl.evaluation.selection, the rule of best.pt; docs/design.md "Best checkpoint");
* ``earliest``: the earliest evaluation with the highest success rate (the sensitivity line);
* ``last``: the final weights (checkpoint.pt), selection-free.

The held-out episodes are the evaluation's grid with ``trials`` per cell; episode k draws its
estimate error and noise from seed ``seed + k``. :func:`check_disjoint` refuses a seed range that
meets the training-time evaluation's seeds or the training envs' seeds.

``--offgrid`` evaluates a second set instead, written beside the first (heldout_offgrid.csv,
heldout_offgrid.json; evaluation only, nothing exported): as many episodes, each drawn whole by
the task from its training distribution (peg-in-hole: the hole offset from U(+-hole_offset_range)
on x and y, not the grid's cells; parl.rollout.grid.drawn_episodes), episode k from seed
OFFGRID_SEED + k, a range apart from the grid set's too. Its grid_x_mm / grid_y_mm columns hold
the offset the task drew.
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import sys
import tempfile
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

from parl import code_trust
from parl.deploy.runtime import POLICY_FILE, SPEC_FILE, WEIGHTS_FILE, load_spec
from parl.evaluation.metrics import torque_variation_at_decisions
from parl.evaluation.phases import phase_metrics, success_by_time_limit
from parl.evaluation.readings import readings
from parl.evaluation.selection import checkpoint_score, is_better
from parl.export import NotExportable
from parl.export import export as export_policy
from parl.replay.policies import open_policy
from parl.report.load import ReportError, find_run_dirs
from parl.rollout.grid import drawn_episodes, evaluate_episodes, grid_episodes
from parl.tasks.registry import task_class
from parl.training.loop import CANDIDATES_DIR

HELDOUT_SEED = 7_000_000   # base seed of the held-out episodes: far from eval.seed (12345) and run seeds
HELDOUT_TRIALS = 5         # episodes per grid cell (45 on the 3x3 grid)
# Base seed of the off-grid held-out set (--offgrid: as many episodes as the grid set, each drawn by
# the task itself): apart from the grid set's and every training-time seed (check_disjoint).
OFFGRID_SEED = 7_500_000
OFFGRID_NAME = "heldout_offgrid"   # its files: heldout_offgrid.csv, heldout_offgrid.json
LAST_N = 8                 # the selection-free mean over the last evaluations
TIME_LIMITS_S = (5.0, 7.5, 10.0, 12.5, 15.0, 17.5, 20.0)   # success as a function of the time limit
PICKS = ("selected", "earliest", "last")
# Where the phase metrics' touch comes from (heldout.json's protocol): a held-out evaluation that
# lacks it took the touch from the F/T reading, which also reads the tool's inertia
# (parl.evaluation.phases); the CLI evaluates such runs again instead of skipping them.
TOUCH_SOURCE = "contact_force"
# The version of heldout.csv's phase columns (heldout.json's protocol; none: 1): 2 adds the touch
# velocity's vertical and horizontal parts (parl.evaluation.phases.TOUCH_COLUMNS), 3 D_tau split at
# the decision boundaries (parl.evaluation.metrics.torque_variation_at_decisions), 4 the peak
# force and A_RMS under each reading (parl.evaluation.readings). The CLI evaluates an older
# evaluation again; every other column comes out the same.
PHASE_COLUMNS_VERSION = 4
MISSING_COLUMNS = {1: "its phase columns lack the touch velocity's vertical and horizontal parts",
                   2: "its episode columns lack D_tau split at the decision boundaries",
                   3: "its episode columns lack the peak force and A_RMS readings (10 Hz low-pass, decision rate, "
                      "after the first second)"}


class HeldoutError(ValueError):
    """A run that cannot be evaluated on held-out episodes; the message names the file."""


# -- seeds ----------------------------------------------------------------------------------------
def seed_range(seed: int, n: int) -> range:
    return range(int(seed), int(seed) + int(n))


def training_time_seeds(cfg) -> dict[str, range]:
    """The seed ranges a run used during training: its evaluation episodes (eval.seed + k) and its
    training envs (seed + i, one per env)."""
    e, a = cfg.eval, cfg.algo
    n_eval = len(e.grid_mm) ** 2 * int(e.trials)
    return {"eval": seed_range(e.seed, n_eval), "train": seed_range(cfg.seed, int(a.get("num_envs", 1)))}


def check_disjoint(heldout: range, used: dict[str, range]) -> None:
    for name, r in used.items():
        lo, hi = max(heldout.start, r.start), min(heldout.stop, r.stop)
        if lo < hi:
            raise HeldoutError(f"held-out seeds [{heldout.start}, {heldout.stop}) overlap the {name} seeds "
                               f"[{r.start}, {r.stop}); choose --seed outside them")


# -- picks ----------------------------------------------------------------------------------------
def evaluations(eval_rows: list[dict]) -> list[dict]:
    """Per evaluation (ascending physics step): success rate, mean final distance, episodes."""
    by: dict[int, list[dict]] = {}
    for r in eval_rows:
        by.setdefault(int(float(r["physics_step"])), []).append(r)
    return [{"physics_step": s, "success_rate": float(np.mean([float(r["success"]) for r in rows])),
             "final_distance": float(np.mean([float(r["final_distance"]) for r in rows])), "episodes": len(rows)}
            for s, rows in sorted(by.items())]


def picks(evals: list[dict]) -> dict[str, int]:
    """Physics step of each pick (see the module doc; ``last`` is the last evaluation)."""
    if not evals:
        raise HeldoutError("no evaluation rows")
    best = None
    for ev in evals:   # ascending: an exact tie keeps the earlier step, as the loop does
        score = checkpoint_score(ev["success_rate"], ev["final_distance"])
        if is_better(score, best and best[0]):
            best = (score, ev["physics_step"])
    top = max(ev["success_rate"] for ev in evals)
    earliest = next(ev["physics_step"] for ev in evals if ev["success_rate"] == top)
    return {"selected": best[1], "earliest": earliest, "last": evals[-1]["physics_step"]}


def selection_free(evals: list[dict], last_n: int = LAST_N) -> dict:
    tail = evals[-last_n:]
    return {"last_success": evals[-1]["success_rate"],
            "last_n": len(tail), "last_n_mean_success": float(np.mean([ev["success_rate"] for ev in tail]))}


def pick_files(run_dir: Path, steps: dict[str, int]) -> dict[str, Path]:
    out = {}
    for pick, step in steps.items():
        f = run_dir / CANDIDATES_DIR / f"eval_{step:09d}.pt"
        if pick == "last" and not f.is_file():
            f = run_dir / "checkpoint.pt"   # the final weights: the last evaluation, then its checkpoint
        if not f.is_file():
            raise HeldoutError(f"{f}: no weights for the {pick} pick (step {step}); runs trained before "
                               "candidates/ existed keep only best.pt and checkpoint.pt")
        out[pick] = f
    return out


# -- evaluation -----------------------------------------------------------------------------------
def read_rows(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def held_episodes(grid_mm, trials: int, seed: int, offgrid: bool = False) -> list[tuple]:
    """The held-out episodes as (episode seed, grid offset mm or None, trial): the grid's cells with
    `trials` each, or (offgrid) as many drawn by the task (parl.rollout.grid.drawn_episodes)."""
    if offgrid:
        return drawn_episodes(len(grid_mm) ** 2 * int(trials), seed)
    return grid_episodes(grid_mm, trials, seed)


def evaluate_pick(run_dir: Path, weights, grid_mm, trials: int, seed: int, episodes=None,
                  offgrid: bool = False) -> list[dict]:
    """Episode rows of one policy on the held-out episodes (held_episodes), with their phase
    metrics. `weights`: a checkpoint file of the run or an exported policy dir
    (parl.replay.policies.open_policy: the same env and deterministic module either way);
    `episodes`: indices k of the held-out episodes to run, in that order (default: all; each is
    seeded and reset on its own, parl.rollout.grid.evaluate)."""
    held = held_episodes(grid_mm, trials, seed, offgrid)
    chosen = held if episodes is None else [held[k] for k in episodes]
    rp = open_policy(weights, run_dir, seed=seed)
    try:
        base = rp.env.base_env
        rows, trajs = evaluate_episodes(rp.env, rp.policy, chosen, base.sim.dt)
        for (ep_seed, _, _), r, tr in zip(chosen, rows, trajs):
            r["episode_seed"] = ep_seed
            r.update(torque_variation_at_decisions(tr["tau"], base.interface.decision_steps))
            r.update(readings(tr, base.interface.decision_steps, base.sim.dt))
            bounds = base.task.phase_bounds(tr)   # None: the task has no phases
            if bounds is not None:
                r.update(phase_metrics(tr, bounds, base.sim.dt))
    finally:
        rp.close()
    return rows


def write_csv(path: Path, rows: list[dict]) -> None:
    cols = list(rows[0])
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols)
        w.writeheader()
        w.writerows(rows)
    tmp.replace(path)


def export_sources(run_dir: Path, steps: dict[str, int]) -> tuple[dict[str, Path], dict[str, str]]:
    """(pick -> its exported policy dir, pick -> why it has none) for the picks of `steps`, from a
    run record's export_selected/ and export_last/ (EXPORTED_PICKS), each checked to hold the
    weights of its pick's step (policy.json source.physics_step); any other pick (earliest) takes
    the export of its step where there is one (the same weights)."""
    dirs, at = {}, {}
    for pick in EXPORTED_PICKS:
        d = run_dir / f"export_{pick}"
        if not (d / "policy.json").is_file():
            raise HeldoutError(f"{d}: no policy.json (the run's {pick} pick is not exported: python -m "
                               f"parl.replay.heldout {run_dir} exports it)")
        step = load_spec(d).get("source", {}).get("physics_step")
        if pick in steps:
            if step != steps[pick]:
                raise HeldoutError(f"{d / 'policy.json'}: source.physics_step={step}, the {pick} pick of "
                                   f"{run_dir / 'eval.csv'} is step {steps[pick]}")
            dirs[pick] = d
        at.setdefault(step, d)
    missing = {}
    for pick, step in steps.items():
        if pick not in dirs:
            if step in at:
                dirs[pick] = at[step]
            else:
                missing[pick] = f"step {step} is not exported (only {', '.join(EXPORTED_PICKS)} are)"
    return dirs, missing


def pick_weights(run_dir: Path, steps: dict[str, int], from_exports: bool) -> tuple[dict[str, Path], dict[str, str]]:
    """(pick -> its weights, pick -> why it has none): the run's checkpoints (pick_files) or, with
    from_exports, its exported policies (export_sources); either goes to evaluate_pick."""
    return export_sources(run_dir, steps) if from_exports else (pick_files(run_dir, steps), {})


def heldout_run(run_dir, trials: int = HELDOUT_TRIALS, seed: int | None = None, export: bool = True,
                log=print, from_exports: bool = False, out_dir=None, episodes=None, offgrid: bool = False) -> dict:
    """Evaluate one finished run's picks on the held-out episodes; returns heldout.json's dict.

    from_exports: the weights are the run's exported policies (export_sources: a committed run
    record needs no checkpoint) instead of its candidates/; a pick without an export is left out
    (heldout.json "not_evaluated"). out_dir: where heldout.csv and heldout.json go (default: the
    run dir). episodes: indices of the held-out episodes to run (default all; a spot check).
    offgrid: the off-grid set (module doc) into heldout_offgrid.csv / .json; seed None: the set's
    base seed (HELDOUT_SEED, OFFGRID_SEED)."""
    run_dir = Path(run_dir)
    out_dir = run_dir if out_dir is None else Path(out_dir)
    summary = json.loads((run_dir / "summary.json").read_text())
    if not summary.get("finished"):
        raise HeldoutError(f"{run_dir}: the run has not finished (summary.json)")
    cfg = OmegaConf.load(run_dir / "config.yaml")
    grid = list(cfg.eval.grid_mm)
    n = len(grid) ** 2 * int(trials)
    seed = (OFFGRID_SEED if offgrid else HELDOUT_SEED) if seed is None else int(seed)
    held = seed_range(seed, n)
    used = training_time_seeds(cfg)
    if offgrid:   # the grid set's seeds: those of the run's heldout.json, else the default ones
        g = run_dir / "heldout.json"
        p = json.loads(g.read_text())["protocol"] if g.is_file() else {"seed_first": HELDOUT_SEED, "seed_stop": HELDOUT_SEED + n}
        used["held-out grid"] = range(int(p["seed_first"]), int(p["seed_stop"]))
    check_disjoint(held, used)
    evals = evaluations(read_rows(run_dir / "eval.csv"))
    steps = picks(evals)
    files, missing = pick_weights(run_dir, steps, from_exports)
    by_step: dict[int, list[dict]] = {}
    rows, figures = [], {}
    for pick in PICKS:
        if pick in missing:
            log(f"  {run_dir.name}: {pick} not evaluated: {missing[pick]}")
            continue
        step = steps[pick]
        if step not in by_step:
            log(f"  {run_dir.name}: {pick} (step {step}) on {len(held) if episodes is None else len(episodes)} "
                f"held-out episodes from {files[pick].relative_to(run_dir)}")
            by_step[step] = evaluate_pick(run_dir, files[pick], grid, int(trials), seed, episodes, offgrid)
        ep = by_step[step]
        rows += [{"pick": pick, "checkpoint_step": step, **r} for r in ep]
        ok = np.array([r["success"] for r in ep], dtype=bool)
        ct = np.array([float(r["completion_time"]) for r in ep])
        figures[pick] = {"physics_step": step, "success_rate": float(ok.mean()),
                         "training_time_success": next(ev["success_rate"] for ev in evals if ev["physics_step"] == step),
                         "success_by_time_limit": {str(k): v for k, v in success_by_time_limit(ok, ct, TIME_LIMITS_S).items()}}
    out_dir.mkdir(parents=True, exist_ok=True)
    name = OFFGRID_NAME if offgrid else "heldout"
    write_csv(out_dir / f"{name}.csv", rows)
    drawn = {"episodes_drawn": "by the task, as in training (reset without grid keywords); grid_x_mm, "
                               "grid_y_mm: the offset it drew", "episodes_n": n} if offgrid else {}
    out = {"protocol": {"grid_mm": grid, "trials": int(trials), "seed_first": held.start, "seed_stop": held.stop, **drawn,
                        "touch": TOUCH_SOURCE, "phase_columns": PHASE_COLUMNS_VERSION, **task_protocol(cfg),
                        **({"episodes": list(episodes)} if episodes is not None else {}),
                        **({"weights": "exports"} if from_exports else {})},
           "picks": figures, "selection_free": selection_free(evals),
           "files": {p: str(f.relative_to(run_dir)) for p, f in files.items()}}
    if missing:
        out["not_evaluated"] = missing
    if export and not from_exports and not offgrid:
        _, why = exports_or_why_not(run_dir, files, only_stale=True)   # the picks' weights do not change
        if why:
            out["not_exported"] = why
            log(f"  not exported: {why}")
    (out_dir / f"{name}.json").write_text(json.dumps(out, indent=2) + "\n")
    return out


def task_protocol(cfg) -> dict:
    """The run's task and its phases (name -> what it is), so the page can name its phase columns
    from the files alone."""
    t = cfg.env.task
    cls = task_class(t.get("name"), t.get("cls"))
    return {"task": cls.name, "phases": dict(cls.phases)}


def refresh_protocol(run_dir: Path) -> bool:
    """Add the task fields (task_protocol) to a heldout.json written before parl recorded them;
    they follow from the run's config, not from its episodes. True if the file changed."""
    f = run_dir / "heldout.json"
    h = json.loads(f.read_text())
    if all(k in h["protocol"] for k in ("task", "phases")):
        return False
    h["protocol"].update(task_protocol(OmegaConf.load(run_dir / "config.yaml")))
    f.write_text(json.dumps(h, indent=2) + "\n")
    return True


def exports_or_why_not(run_dir: Path, files: dict[str, Path], only_stale: bool = False) -> tuple[list[str], str]:
    """export_picks: (the picks exported, ""), or ([], why the run's task cannot be exported: a
    task without a robot-state observer has no policy a robot could run)."""
    try:
        return export_picks(run_dir, files, only_stale), ""
    except NotExportable as e:
        return [], str(e)


EXPORTED_PICKS = ("selected", "last")


def export_picks(run_dir: Path, files: dict[str, Path], only_stale: bool = False) -> list[str]:
    """Export the selected and last policies to <run>/export_<pick>/ (parl.export); with
    only_stale, only those whose dir lacks a file today's export writes (an artifact of an older
    parl). Returns the picks exported."""
    done = []
    for pick in EXPORTED_PICKS:
        if only_stale and exported(run_dir, pick):
            continue
        f = files[pick]
        export_policy(run_dir, "last" if f.name == "checkpoint.pt" else str(f), run_dir / f"export_{pick}")
        done.append(pick)
    return done


def exported(run_dir: Path, pick: str) -> bool:
    """Whether <run>/export_<pick>/ holds every file today's export writes."""
    return all((run_dir / f"export_{pick}" / f).is_file() for f in (SPEC_FILE, WEIGHTS_FILE, POLICY_FILE))


def stale(run_dir: Path, name: str = "heldout") -> str:
    """Why the run's existing held-out evaluation (<name>.json) must be redone ("" if it stands or
    there is none)."""
    f = run_dir / f"{name}.json"
    if not f.is_file():
        return ""
    try:
        heldout_json = json.loads(f.read_text())
    except (ValueError, OSError) as e:
        return f"unreadable: {e}"
    protocol = heldout_json.get("protocol", {}) if isinstance(heldout_json, dict) else {}
    if protocol.get("touch") != TOUCH_SOURCE:
        return "its phase metrics took the touch from the F/T reading (an acceleration read as a touch)"
    version = protocol.get("phase_columns", 1)
    if version < PHASE_COLUMNS_VERSION:
        return MISSING_COLUMNS.get(version, MISSING_COLUMNS[1])
    return ""


def same_cell(a: str, b: str) -> bool:
    """Two CSV cells alike: equal as text, or as numbers to 1e-12 relative (NaN equals NaN)."""
    if a == b:
        return True
    try:
        x, y = float(a), float(b)
    except ValueError:
        return False
    return (math.isnan(x) and math.isnan(y)) or abs(x - y) <= 1e-12 * max(1.0, abs(x), abs(y))


def refresh_record(run_dir: Path, log=print, episodes=None) -> list[str]:
    """A committed run record's heldout.csv brought up to this version's columns from its exported
    policies, in place: the exported picks are evaluated again on the record's own held-out episodes
    (heldout.json's trials and seeds), every committed cell must come out the same (to 1e-12; else
    HeldoutError and nothing is written), and the columns it lacks are added (NaN on the rows of a
    pick without an export, and of the episodes left out where `episodes`, indices of the held-out
    episodes, names a subset). Returns the added columns."""
    run_dir = Path(run_dir)
    h = json.loads((run_dir / "heldout.json").read_text())
    old = read_rows(run_dir / "heldout.csv")
    if not old or "episode_seed" not in old[0]:
        raise HeldoutError(f"{run_dir / 'heldout.csv'}: no episode_seed column (older than the record format); "
                           "evaluate the run's checkpoints again instead")
    protocol = h["protocol"]
    with tempfile.TemporaryDirectory() as tmp:
        heldout_run(run_dir, int(protocol["trials"]), int(protocol["seed_first"]), export=False, log=log,
                    from_exports=True, out_dir=Path(tmp), episodes=episodes)
        new = read_rows(Path(tmp) / "heldout.csv")
    by_key = {(r["pick"], r["episode_seed"]): r for r in new}
    added = [c for c in new[0] if c not in old[0]]
    refreshed, rows = set(), []
    for r in old:
        n = by_key.get((r["pick"], r["episode_seed"]))
        if n is not None:
            bad = [c for c in r if c in n and not same_cell(r[c], n[c])]
            if bad:
                raise HeldoutError(f"{run_dir}: pick {r['pick']} episode {r['episode_seed']} does not reproduce its "
                                   f"committed {bad[0]} ({r[bad[0]]} against {n[bad[0]]}); nothing written")
            refreshed.add(r["pick"])
        rows.append({**r, **{c: (n[c] if n is not None else "nan") for c in added}})
    order = [c for c in new[0] if c in rows[0]] + [c for c in rows[0] if c not in new[0]]   # a fresh evaluation's
    write_csv(run_dir / "heldout.csv", [{c: r[c] for c in order} for r in rows])
    protocol["phase_columns"] = PHASE_COLUMNS_VERSION
    protocol["refreshed_from_exports"] = {"columns": added, "picks": sorted(refreshed),
                                          "not_refreshed": sorted({r["pick"] for r in old} - refreshed)}
    (run_dir / "heldout.json").write_text(json.dumps(h, indent=2) + "\n")
    return added


def finished_runs(paths) -> list[Path]:
    runs = []
    for d in find_run_dirs(paths):
        s = d / "summary.json"
        if s.is_file() and json.loads(s.read_text()).get("finished"):
            runs.append(d)
    return runs


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m parl.replay.heldout", description=__doc__.split("\n\n")[0])
    p.add_argument("paths", nargs="+", help="run dirs or sweep dirs (every finished run under them)")
    p.add_argument("--trials", type=int, default=HELDOUT_TRIALS, help="episodes per grid cell (default 5)")
    p.add_argument("--seed", type=int, default=None,
                   help=f"base seed of the held-out episodes (default {HELDOUT_SEED}; with --offgrid {OFFGRID_SEED})")
    p.add_argument("--redo", action="store_true", help="evaluate runs that already have heldout.json again")
    p.add_argument("--no-export", action="store_true", help="skip the export of the selected and last policies")
    p.add_argument("--from-exports", action="store_true",
                   help="evaluate the runs' exported policies (export_selected/, export_last/: a committed run "
                        "record) instead of their checkpoints; needs --out")
    p.add_argument("--offgrid", action="store_true",
                   help="the second held-out set: episodes drawn by the task from its training range, not the grid's "
                        f"cells, into {OFFGRID_NAME}.csv / .json (evaluation only)")
    p.add_argument("--refresh-record", action="store_true",
                   help="bring committed run records (a page's runs/) up to this version's heldout.csv columns in "
                        "place, from their exports: every committed cell must reproduce, the missing columns are added")
    p.add_argument("--out", default=None,
                   help="write each run's heldout.csv and heldout.json to OUT/<run name>/ instead of the run dir")
    code_trust.add_argument(p)
    args = p.parse_args(argv)
    code_trust.apply_arguments(args)
    if args.trials < 1:
        p.error(f"--trials must be >= 1, got {args.trials}")
    if args.from_exports and args.out is None:
        p.error("--from-exports needs --out (the run records' own heldout.csv is the evidence it is checked against; "
                "pass their parent dir as --out to replace them)")
    try:
        runs = finished_runs(args.paths)
    except (ReportError, ValueError, OSError) as e:   # no run dir there, an unreadable summary.json
        print(f"parl.replay.heldout: {e}", file=sys.stderr)
        return 2
    if not runs:
        print("parl.replay.heldout: no finished run under " + " ".join(args.paths), file=sys.stderr)
        return 2
    dest = {run: run if args.out is None else Path(args.out) / run.name for run in runs}
    if len(set(dest.values())) < len(runs):
        same = sorted({str(d) for d in dest.values() if list(dest.values()).count(d) > 1})
        print(f"parl.replay.heldout: --out: runs of the same name would share {same[0]}; give their sweeps "
              "one at a time", file=sys.stderr)
        return 2
    failed = 0
    if args.refresh_record:
        for i, run in enumerate(runs, 1):
            why = stale(run)
            if not why:
                print(f"[{i}/{len(runs)}] {run}: up to date")
                continue
            print(f"[{i}/{len(runs)}] {run}: {why}: refreshing from its exports")
            try:
                added = refresh_record(run, log=print)
            except (HeldoutError, FileNotFoundError, KeyError, ValueError) as e:
                print(f"parl.replay.heldout: {run}: {e}", file=sys.stderr)
                failed += 1
                continue
            print(f"  added: {', '.join(added) or 'nothing'}")
        return 2 if failed else 0
    name = OFFGRID_NAME if args.offgrid else "heldout"
    for i, run in enumerate(runs, 1):
        where = dest[run]
        why = stale(where, name)
        if why:
            print(f"[{i}/{len(runs)}] {run}: {name}.json is out of date ({why}): evaluating again")
        elif (where / f"{name}.json").is_file() and not args.redo:
            print(f"[{i}/{len(runs)}] {run}: {where / name}.json exists, skipped (--redo to evaluate again)")
            if where != run or args.offgrid:
                continue
            try:   # what an older parl wrote is brought up to date: the task fields, the exports
                if refresh_protocol(run):
                    print("  heldout.json: the task and its phases added")
                h = json.loads((run / "heldout.json").read_text())
                if not args.no_export and "not_exported" not in h:
                    done, why = exports_or_why_not(run, {p: run / f for p, f in h["files"].items()}, only_stale=True)
                    if done:
                        print(f"  exports refreshed: {', '.join(done)}")
                    if why:
                        print(f"  not exported: {why}")
            except (KeyError, ValueError, OSError) as e:
                print(f"parl.replay.heldout: {run}: cannot bring it up to date: {e}", file=sys.stderr)
                failed += 1
            continue
        else:
            print(f"[{i}/{len(runs)}] {run}" + ("" if where == run else f" -> {where}"))
        try:
            out = heldout_run(run, args.trials, args.seed, export=not args.no_export,
                              from_exports=args.from_exports, out_dir=where, offgrid=args.offgrid)
        except (HeldoutError, FileNotFoundError, ValueError) as e:
            print(f"parl.replay.heldout: {run}: {e}", file=sys.stderr)
            failed += 1
            continue
        sel = out["picks"]["selected"]
        print(f"  selected step {sel['physics_step']}: training-time success {sel['training_time_success']:.3f}, "
              f"held-out {sel['success_rate']:.3f}")
    return 2 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
