"""`python -m parl.replay.failures SWEEP_OR_RUN_DIR ... [--last 8] [--bins 0,2,3,5]`: where a
run's evaluation failures are, against the goal-estimate error of each episode.

Every evaluation replays the same 27 episodes (episode k: seed eval.seed + k, its grid cell and
trial; parl.rollout.grid.grid_episodes), so the goal-estimate error an episode starts with (the
Table I draw, |goal_hat - goal| in x-y) is the same at every evaluation. This redraws those
errors with each run's own config (one env reset per episode, no policy) and prints, per run, the
failure rate over its last `--last` whole evaluations (all episodes: 100 % minus the success a
run sustains over that stretch), in each error bin, and per grid position:
a policy that inserts only where the estimate is close fails in the top bin, one that has not
learned the task fails everywhere. Exit status 2 on bad input.
"""
from __future__ import annotations

import argparse
import sys

import numpy as np
from omegaconf import DictConfig, OmegaConf

from parl import code_trust
from parl.config import env_kwargs, upgrade_config
from parl.config_fields import ConfigError
from parl.envs.factory import make_env
from parl.report.load import ReportError, label, load
from parl.rollout.grid import grid_episodes


def estimate_errors_mm(cfg) -> np.ndarray:
    """(27, 2) goal-estimate error (goal_hat - goal, x-y, mm) of each evaluation episode, drawn
    as the evaluation draws it (env seeded with the episode seed, reset with its hole offset)."""
    cfg = cfg if isinstance(cfg, DictConfig) else upgrade_config(OmegaConf.create(cfg))
    env = make_env(**env_kwargs(cfg), seed=0)
    base, e = env.base_env, cfg.eval
    out = []
    for seed, (gx, gy), _ in grid_episodes(list(e.grid_mm), e.trials, e.seed):
        env.set_seed(seed)
        base._reset(hole_offset=np.array([gx, gy]) / 1000.0)
        out.append(1000.0 * (base.sim.goal_hat - base.sim.goal)[:2])
    return np.array(out)


def episode_failures(ev, steps, episodes) -> np.ndarray:
    """(len(steps), episodes) array, 1 where an evaluation episode failed, columns in episode order
    k. `ev`: eval.csv's columns (name -> array); `episodes`: the run's
    parl.rollout.grid.grid_episodes. Each row is matched by its grid cell and trial, so the
    result does not depend on the order the rows were written in."""
    index = {(float(gx), float(gy), int(t)): k for k, (_, (gx, gy), t) in enumerate(episodes)}
    fail = np.full((len(steps), len(index)), np.nan)
    for i, s in enumerate(steps):
        m = np.asarray(ev["physics_step"]) == s
        cols = (np.asarray(ev[c])[m] for c in ("grid_x_mm", "grid_y_mm", "trial", "success"))
        for gx, gy, t, ok in zip(*cols):
            k = index.get((float(gx), float(gy), int(t)))
            if k is None:
                raise ReportError(f"eval.csv row at physics_step {s}: grid cell ({gx}, {gy}) trial {t} "
                                  f"is not one of the run's evaluation episodes (eval.grid_mm, eval.trials)")
            fail[i, k] = 1.0 - float(ok)
    if np.isnan(fail).any():
        raise ReportError(f"eval.csv: an evaluation at physics_step(s) {sorted(set(np.array(steps)[np.isnan(fail).any(1)]))} "
                          "lacks some of its episodes (a cell and trial repeated)")
    return fail


def failure_table(groups, last: int, bins: list[float]) -> str:
    """Markdown: per run, failure rates by goal-estimate error bin (the last bin also takes errors
    above its upper edge) and by grid cell, over the run's last `last` whole evaluations."""
    edges = list(bins)
    names = [f"{a:g}-{b:g} mm" for a, b in zip(edges[:-2], edges[1:-1])] + [f">= {edges[-2]:g} mm"]
    head = ["Method", "Seed", "Evaluations", "fail, all episodes", *(f"fail, error {n}" for n in names),
            "fail by grid cell (x, y mm)"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    counts = set()
    errors = {}                          # runs with the same env and eval settings draw the same errors
    for a, runs in groups.items():
        for r in sorted(runs, key=lambda r: r.seed):
            cfg = upgrade_config(OmegaConf.create(r.config))
            key = repr(env_kwargs(cfg)) + OmegaConf.to_yaml(cfg.eval)
            if key not in errors:
                errors[key] = np.linalg.norm(estimate_errors_mm(cfg), axis=1)
            err = errors[key]
            n_ep = len(err)
            ev = r.eval
            steps = [s for s in r.eval_steps() if int((ev["physics_step"] == s).sum()) == n_ep][-last:]
            if not steps:
                lines.append(f"| {label(a)} | {r.seed} | 0 | - | " + " | ".join("-" for _ in names) + " | - |")
                continue
            episodes = grid_episodes(list(cfg.eval.grid_mm), cfg.eval.trials, cfg.eval.seed)
            fail = episode_failures(ev, steps, episodes)            # (evals, episodes)
            which = np.digitize(err, edges[1:-1])
            per_bin = [f"{100 * fail[:, which == b].mean():.0f} %" if (which == b).any() else "-"
                       for b in range(len(names))]
            cells = {}
            for k, (_, xy, _) in enumerate(episodes):
                cells.setdefault(xy, []).append(k)
            by_cell = ", ".join(f"({gx:+.0f}, {gy:+.0f}) {100 * fail[:, ks].mean():.0f} %"
                                for (gx, gy), ks in sorted(cells.items()) if fail[:, ks].any())
            lines.append(f"| {label(a)} | {r.seed} | {len(steps)} | {100 * fail.mean():.0f} % | " + " | ".join(per_bin)
                         + f" | {by_cell or 'none'} |")
            counts.add(tuple(int(c) for c in np.bincount(which, minlength=len(names))))
    note = ""
    if len(counts) == 1:
        (c,) = counts
        note = ("\nEpisodes per error bin (of the " + str(sum(c)) + " an evaluation replays): "
                + ", ".join(f"{n} {k}" for n, k in zip(names, c)) + ".\n")
    elif counts:
        note = "\nThe runs' evaluations draw different goal-estimate errors (different eval or task settings).\n"
    return "\n".join(lines) + "\n" + note


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m parl.replay.failures", description=__doc__.split("\n\n")[0])
    ap.add_argument("paths", nargs="+", help="sweep or run dirs")
    ap.add_argument("--last", type=int, default=8, help="whole evaluations per run, the latest (default 8)")
    ap.add_argument("--bins", default="0,2,3,5", help="edges of the goal-estimate error bins, mm, increasing")
    ap.add_argument("--out", default=None, help="also write the table to this Markdown file")
    code_trust.add_argument(ap)
    a = ap.parse_args(argv)
    code_trust.apply_arguments(a)
    try:
        bins = [float(x) for x in a.bins.split(",")]
    except ValueError:
        bins = []
    if len(bins) < 2 or any(b <= c for c, b in zip(bins, bins[1:])) or min(bins) < 0:
        print(f"parl.replay.failures: --bins={a.bins!r}: allowed: two or more increasing edges >= 0, "
              "comma-separated (mm)", file=sys.stderr)
        return 2
    if a.last < 1:
        print(f"parl.replay.failures: --last={a.last}: allowed: >= 1", file=sys.stderr)
        return 2
    try:
        table = failure_table(load(a.paths), a.last, bins)
    except (ReportError, ConfigError, code_trust.UntrustedCode) as e:   # a run whose config builds no env
        print(f"parl.replay.failures: {e}", file=sys.stderr)
        return 2
    if a.out:
        with open(a.out, "w") as f:
            f.write(f"# Evaluation failures by goal-estimate error\n\n`python -m parl.replay.failures "
                    f"{' '.join(a.paths)} --last {a.last} --bins {a.bins}`\n\n{table}")
    print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
