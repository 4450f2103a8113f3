"""`python -m parl.replay.episodes RUN_DIR [--blocks 10] [--show 3] [--tail 24]`: how did the
training episodes a run's learner is replaying end?

Reads checkpoint.pt's replay buffer (the transitions the critics learn from, newest
algo.buffer_size decisions) and splits it into episodes. Per block of consecutive episodes:
how many ended terminated (by the task: a success, or a task's own failure such as a force
abort) rather than by the time limit, their length in decisions, their return (the rewards the
learner stores: with absorbing success a success carries its credit) and the largest force
magnitude the policy observed (its noisy F/T observation, N). Then the last decisions of the
newest `--show` terminated episodes: the observed force and goal distance, the physical action
(`interface.decode`) and the reward. Where the evaluation grid says *that* a policy fails, this
says what the learner saw on the way: e.g. VICES on surface following ended a third of its
episodes in the force abort, its z increment pushing at the target below the plate.

The replay stores no success flag: terminated covers success and failure alike; the task's
reward (a success bonus) tells them apart. Exit status 2 on bad input.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from parl import code_trust
from parl.replay.buffer import ReplayColumns, episode_spans


def observation_slices(env) -> dict[str, slice]:
    """Where each entry of the policy observation lies in its flat vector (make_env's order)."""
    from parl.envs.factory import observation_keys
    keys, at, out = observation_keys(env), 0, {}
    for k in keys.parts:
        width = int(env.observation_spec[k].shape[-1])
        out[k] = slice(at, at + width)
        at += width
    return out


def episode_table(reward: np.ndarray, spans: list[tuple[int, int]], terminated: np.ndarray,
                  force: np.ndarray | None, blocks: int) -> list[dict]:
    """Per block of consecutive ended episodes (`spans`: episode_spans, oldest first): episodes,
    terminated share, median and range of length, mean return, median peak force (None without a
    force observation)."""
    if not spans:
        return []
    rows = []
    for chunk in np.array_split(np.arange(len(spans)), min(blocks, len(spans))):
        sel = [spans[i] for i in chunk]
        lengths = np.array([b - a + 1 for a, b in sel])
        rows.append({
            "episodes": f"{chunk[0]}-{chunk[-1]}",
            "terminated": float(np.mean([terminated[b] for _, b in sel])),
            "length": float(np.median(lengths)),
            "length_range": (int(lengths.min()), int(lengths.max())),
            "return": float(np.mean([reward[a:b + 1].sum() for a, b in sel])),
            "peak_force": None if force is None else float(np.median([force[a:b + 1].max() for a, b in sel])),
        })
    return rows


def _fmt(v, spec):
    return "-" if v is None else format(v, spec)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m parl.replay.episodes", description=__doc__.split("\n\n")[0])
    ap.add_argument("run", type=Path, help="a run dir with checkpoint.pt")
    ap.add_argument("--blocks", type=int, default=10, help="blocks of consecutive episodes (default 10)")
    ap.add_argument("--show", type=int, default=3, help="terminated episodes to show decision by decision (default 3)")
    ap.add_argument("--tail", type=int, default=24, help="their last decisions shown (default 24)")
    code_trust.add_argument(ap)
    a = ap.parse_args(argv)
    code_trust.apply_arguments(a)
    for name in ("blocks", "tail"):
        if getattr(a, name) < 1:
            print(f"parl.replay.episodes: --{name}={getattr(a, name)}: allowed: >= 1", file=sys.stderr)
            return 2
    if a.show < 0:
        print(f"parl.replay.episodes: --show={a.show}: allowed: >= 0", file=sys.stderr)
        return 2
    if not (a.run / "checkpoint.pt").is_file():
        print(f"parl.replay.episodes: {a.run}: no checkpoint.pt (the replay buffer is saved there)", file=sys.stderr)
        return 2
    from parl.training.checkpoint import load_run_policy
    try:
        rp = load_run_policy(a.run, "last")
        col = ReplayColumns(rp.ck)
    except ValueError as e:
        print(f"parl.replay.episodes: {a.run}: {e}", file=sys.stderr)
        return 2
    reward, done, term = col.flag("next.reward"), col.flag("next.done"), col.flag("next.terminated")
    obs = col("observation").numpy()
    at = observation_slices(rp.env)
    scale = float(rp.cfg.env.obs_scale.force)
    force = np.linalg.norm(obs[:, at["wrench"]][:, :3], axis=1) * scale if "wrench" in at else None
    spans = episode_spans(done)
    rows = episode_table(reward, spans, term, force, a.blocks)
    if not rows:
        print(f"parl.replay.episodes: {a.run}: no episode ended in the replay buffer ({col.n} transitions)", file=sys.stderr)
        return 2
    print(f"{a.run.name}: {col.n:,} replayed transitions, {len(spans)} ended episodes, "
          f"{int(sum(term[b] for _, b in spans))} of them terminated (gamma {float(rp.cfg.algo.gamma)})\n")
    print("| episodes (oldest first) | terminated | decisions, median (range) | return, mean | peak |F| observed, median (N) |")
    print("|---|---|---|---|---|")
    for r in rows:
        lo, hi = r["length_range"]
        print(f"| {r['episodes']} | {100 * r['terminated']:.0f} % | {r['length']:.0f} ({lo}-{hi}) | "
              f"{r['return']:.1f} | {_fmt(r['peak_force'], '.1f')} |")
    interface = rp.env.base_env.interface
    ended = [s for s in spans if term[s[1]]][-a.show:] if a.show else []
    scale_len = float(rp.cfg.env.obs_scale.length)
    actions = col("action").numpy().astype(np.float64) if ended else None
    for first, last in ended:
        print(f"\nterminated episode of {last - first + 1} decisions (replay rows {first}-{last}), its last {a.tail}:")
        print("| decision | |F| observed (N) | goal_rel (mm) | physical action | reward |")
        print("|---|---|---|---|---|")
        for i in range(max(first, last - a.tail + 1), last + 1):
            act = interface.decode(actions[i])
            g = obs[i, at["goal_rel"]] * scale_len * 1000 if "goal_rel" in at else None
            print(f"| {i - first} | {_fmt(None if force is None else force[i], '.2f')} | "
                  f"{'-' if g is None else np.array2string(g, precision=1, suppress_small=True)} | "
                  f"{np.array2string(act, precision=4, suppress_small=True, max_line_width=200)} | {reward[i]:.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
