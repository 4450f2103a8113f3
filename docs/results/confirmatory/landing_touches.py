"""Where and how does a held-out episode first touch the block?

  python docs/results/confirmatory/landing_touches.py RUN_DIR [RUN_DIR ...] [--pick selected|last|earliest] [--from-exports] [--csv out.csv]

Replays the held-out episodes of a run's pick (the seeds and hole offsets of its heldout.json,
parl.rollout.grid) with the policy's deterministic actions and classifies each first touch
(parl.evaluation.phases.touch_index): on the top face (the tip at the top's height) or inside the
hole (below it, on the wall or the bottom), the tip's distance from the hole axis, and the slide's
direction (degrees from +x, away from the robot). With the peak in the 50 ms after touch per
v_n + mu v_t (the held-out page's landing check) it says which landings read under the contact
model's band and why: parl.replay.validation measures a sliding landing's dependence on its
direction. The policy is the pick's checkpoint in the run dir's candidates/ or, with --from-exports,
its exported policy (export_selected/, export_last/ of a committed run record, read as data:
parl.replay.heldout.pick_weights, parl.replay.policies).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd

IN_HOLE_M = 0.0005     # a touch this far below the top face is inside the hole


def touches(run_dir: Path, pick: str = "selected", from_exports: bool = False, episodes=None) -> pd.DataFrame:
    """One row per held-out episode that touches (episodes: indices of the held-out episodes to
    replay, in that order; default all; each is seeded and reset on its own)."""
    from parl.rollout.grid import grid_episode_steps, grid_episodes
    from parl.evaluation.phases import FIRST_CONTACT_WINDOW_S, sliding_landing_speed, touch_index
    from parl.replay.heldout import HeldoutError, pick_weights
    from parl.replay.policies import open_policy
    from parl.report.heldout import PEG_BLOCK_FRICTION

    h = json.loads((run_dir / "heldout.json").read_text())
    proto = h["protocol"]
    weights, missing = pick_weights(run_dir, {pick: int(h["picks"][pick]["physics_step"])}, from_exports)
    if pick in missing:
        raise HeldoutError(f"{run_dir}: the {pick} pick has no export: {missing[pick]}")
    rp = open_policy(weights[pick], run_dir, seed=proto["seed_first"])
    rows = []
    try:
        base = rp.env.base_env
        every = grid_episodes(proto["grid_mm"], proto["trials"], proto["seed_first"])
        for seed, xy, trial in (every if episodes is None else [every[k] for k in episodes]):
            for _ in grid_episode_steps(rp.env, rp.policy, seed, np.asarray(xy, float) / 1000.0):
                pass
            tr = base.episode_trajectory()
            k = touch_index(tr)
            if k is None:
                continue
            pos, vel = np.asarray(tr["pos"][k]), np.asarray(tr["vel"][max(k - 1, 0)])
            hole = np.asarray(base.sim.hole_top)
            stop = k + int(round(FIRST_CONTACT_WINDOW_S / base.sim.dt))
            peak = float(np.max(np.linalg.norm(np.asarray(tr["force"])[k:stop, :3], axis=1)))
            v_n, v_t = abs(float(vel[2])), float(np.linalg.norm(vel[:2]))
            rows.append({"run": run_dir.name, "episode_seed": seed, "where": "in hole" if pos[2] < hole[2] - IN_HOLE_M else "top face",
                         "axis_distance_mm": 1e3 * float(np.linalg.norm(pos[:2] - hole[:2])),
                         "slide_deg": float(np.degrees(np.arctan2(vel[1], vel[0])) % 360.0),
                         "v_n_mm_s": 1e3 * v_n, "v_t_mm_s": 1e3 * v_t, "peak_N": peak,
                         "per_vn_mu_vt": peak / sliding_landing_speed(v_n, v_t, PEG_BLOCK_FRICTION)})
    finally:
        rp.close()
    return pd.DataFrame(rows)


def direction_class(deg: float) -> str:
    """Toward the robot (-x, 135-225 deg), away from it (+x, 315-45) or sideways."""
    if 135.0 <= deg <= 225.0:
        return "toward the robot"
    if deg >= 315.0 or deg <= 45.0:
        return "away from the robot"
    return "sideways"


def summary(df: pd.DataFrame) -> pd.DataFrame:
    d = df.assign(slide=[direction_class(a) if w == "top face" else "-" for a, w in zip(df["slide_deg"], df["where"])])
    return (d.groupby(["run", "where", "slide"])
            .agg(episodes=("peak_N", "size"), per_vn_mu_vt=("per_vn_mu_vt", "median"),
                 axis_distance_mm=("axis_distance_mm", "median"), v_n_mm_s=("v_n_mm_s", "median"),
                 v_t_mm_s=("v_t_mm_s", "median"))
            .reset_index())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--pick", default="selected", choices=("selected", "last", "earliest"))
    ap.add_argument("--from-exports", action="store_true",
                    help="replay the run's exported policies (export_selected/, export_last/) instead of its checkpoints")
    ap.add_argument("--csv", type=Path, default=None, help="write the per-episode rows here")
    a = ap.parse_args(argv)
    for r in a.runs:
        if not (r / "heldout.json").is_file():
            print(f"landing_touches: {r}: no heldout.json (run `python -m parl.replay.heldout {r}` first)", file=sys.stderr)
            return 2
    from parl.replay.heldout import HeldoutError

    try:
        df = pd.concat([touches(r, a.pick, a.from_exports) for r in a.runs], ignore_index=True)
    except (HeldoutError, FileNotFoundError) as e:   # a pick without weights, an export of another step or run
        print(f"landing_touches: {e}", file=sys.stderr)
        return 2
    if a.csv:
        df.to_csv(a.csv, index=False)
    with pd.option_context("display.width", 200, "display.max_columns", 20):
        print(summary(df).round(1).to_string(index=False))
    return 0


if __name__ == "__main__":
    sys.exit(main())
