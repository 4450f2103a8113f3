"""python -m parl.replay.video <run> --checkpoint best [--out file.mp4] [--grid-x MM --grid-y MM]

Rebuilds the env and the actor of a run from its checkpoint (best.pt, checkpoint.pt or a .pt file;
parl.training.checkpoint, as parl.export does) and its config, runs one deterministic
evaluation episode (the hole offset of one grid cell, the run's eval seed) and renders it offscreen
with mujoco.Renderer at --fps frames per second (default 25). The joint positions are recorded
after every decision step of the episode (62.5 Hz for 16-tick decisions; parl.sim is not changed)
and each frame replays the last recorded state at or before its time.

Output: MP4 (H.264) through imageio + imageio-ffmpeg (the ffmpeg binary ships in its wheel);
without them, a PNG sequence in a directory named after --out, with a message saying so.
Exit status: 0 written; 2 bad run dir / checkpoint; 3 offscreen rendering unavailable (one message,
no traceback). The GL backend: $MUJOCO_GL if set, else the first of egl, osmesa that renders.
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np
import torch

from parl import code_trust
from parl.sim.gl_backend import RenderUnavailable, pick_gl_backend
from parl.training.checkpoint import CheckpointError, checkpoint_path, load_run_policy

EXIT_NO_RENDER = 3


def record_episode(env, actor, seed: int, hole_offset_m):
    """One deterministic episode; (times s, qpos per record, success, final distance m)."""
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    base = env.base_env
    sim = base.sim
    env.set_seed(seed)
    ts, qs = [], []

    def rec(*_):
        ts.append(sim.tick * sim.dt)
        qs.append(sim.d.qpos.copy())

    max_steps = sim.max_ticks // base.interface.decision_steps + 2
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        td = env.reset(hole_offset=hole_offset_m)
        rec()
        env.rollout(max_steps, actor, tensordict=td, auto_reset=False, break_when_any_done=True, callback=rec)
    return np.asarray(ts), np.stack(qs), bool(sim.success), float(sim.distance())


def render_frames(sim, ts, qs, fps: float, width: int, height: int):
    """Frames (H, W, 3 uint8) at ``fps``: each shows the last recorded qpos at or before its time."""
    import mujoco

    from parl.sim.camera import allow_offscreen_size, overview_camera

    m, d = sim.m, sim.d
    allow_offscreen_size(m, width, height)
    cam = overview_camera(sim)
    n = int(np.floor(ts[-1] * fps)) + 1
    idx = np.clip(np.searchsorted(ts, np.arange(n) / fps, side="right") - 1, 0, len(ts) - 1)
    frames = []
    with mujoco.Renderer(m, height, width) as r:
        for i in idx:
            d.qpos[:] = qs[i]
            mujoco.mj_forward(m, d)
            r.update_scene(d, camera=cam)
            frames.append(r.render().copy())
    return frames


def write_video(frames, out: Path, fps: float) -> tuple[Path, str]:
    """MP4 through imageio-ffmpeg; else a PNG sequence in ``out`` without suffix (+ '_frames')."""
    out.parent.mkdir(parents=True, exist_ok=True)
    try:
        import imageio.v2 as iio
        import imageio_ffmpeg  # noqa: F401 - the ffmpeg binary
    except ImportError:
        from matplotlib.image import imsave
        d = out.with_suffix("").parent / (out.stem + "_frames")
        d.mkdir(parents=True, exist_ok=True)
        for i, f in enumerate(frames):
            imsave(d / f"frame_{i:05d}.png", f)
        return d, "imageio/imageio-ffmpeg not installed: wrote a PNG sequence instead of an MP4"
    with iio.get_writer(out, fps=fps, codec="libx264", quality=7, pixelformat="yuv420p",
                        macro_block_size=16) as w:
        for f in frames:
            w.append_data(f)
    return out, ""


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m parl.replay.video", description=__doc__.splitlines()[0])
    p.add_argument("run", help="a run dir (config.yaml and best.pt)")
    p.add_argument("--checkpoint", default="best", help="'best' (best.pt of the run), 'last' (its checkpoint.pt) "
                   "or a path to a .pt file holding {'actor': state_dict} or a learner state")
    p.add_argument("--out", default=None, help="output file (default: <run>/video_best.mp4)")
    p.add_argument("--grid-x", type=float, default=0.0, help="hole offset x of the episode, mm")
    p.add_argument("--grid-y", type=float, default=0.0, help="hole offset y of the episode, mm")
    p.add_argument("--seed", type=int, default=None, help="episode seed (default: the run's eval.seed)")
    p.add_argument("--fps", type=float, default=25.0)
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    code_trust.add_argument(p)
    a = p.parse_args(argv)
    code_trust.apply_arguments(a)

    run = Path(a.run)
    out = Path(a.out) if a.out else run / f"video_{Path(a.checkpoint).stem}.mp4"
    ck_path = checkpoint_path(run, a.checkpoint)
    for f in (run / "config.yaml", ck_path):      # cheap input checks before probing GL
        if not f.is_file():
            print(f"parl.replay.video: error: {f}: no such file (a run dir with config.yaml; best.pt "
                  "once it has evaluated)", file=sys.stderr)
            return 2
    try:
        gl = pick_gl_backend()
    except RenderUnavailable as e:
        print(f"parl.replay.video: {e}", file=sys.stderr)
        return EXIT_NO_RENDER
    if gl and "mujoco" not in sys.modules:
        os.environ["MUJOCO_GL"] = gl
        if gl in ("egl", "osmesa"):
            os.environ.setdefault("PYOPENGL_PLATFORM", gl)
    try:
        rp = load_run_policy(run, a.checkpoint)
    except CheckpointError as e:
        print(f"parl.replay.video: error: {e}", file=sys.stderr)
        return 2
    env, actor, cfg, ck = rp.env, rp.actor, rp.cfg, rp.ck
    seed = int(cfg.eval.seed) if a.seed is None else a.seed   # record_episode seeds the env with it
    ts, qs, success, dist = record_episode(env, actor, seed, [a.grid_x / 1000.0, a.grid_y / 1000.0])
    try:
        frames = render_frames(env.base_env.sim, ts, qs, a.fps, a.width, a.height)
    except Exception as e:  # noqa: BLE001 - GL failures surface as assorted exception types
        print(f"parl.replay.video: offscreen rendering unavailable: {type(e).__name__}: {e}", file=sys.stderr)
        return EXIT_NO_RENDER
    path, note = write_video(frames, out, a.fps)
    if note:
        print(f"parl.replay.video: {note}", file=sys.stderr)
    step = ck.get("physics_step") if isinstance(ck, dict) else None
    print(f"parl.replay.video: wrote {path} ({len(frames)} frames at {a.fps:g} fps, MUJOCO_GL={gl or 'default'}; "
          f"checkpoint {a.checkpoint}{f' at physics step {step:,}' if step is not None else ''}, hole offset "
          f"({a.grid_x:+g}, {a.grid_y:+g}) mm, seed {seed}: {'success' if success else 'failure'}, "
          f"final distance {1000 * dist:.2f} mm)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
