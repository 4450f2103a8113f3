"""Sim-to-sim transfer check: an exported policy, through the deployment runtime, on a perturbed simulator.

    python -m parl.replay.transfer <run dir> [--checkpoint best|last] [--out DIR]
                                   [--conditions nominal,friction_0.5,...] [--grid 3] [--workers 1]

The policy is exported with parl.export (to DIR/export_<checkpoint>), loaded by `PolicyRuntime`
and run at 100 Hz against `SimRobot` (the same path a real robot would take), under each
condition below. Every condition runs the same trials with the same seeds (paired comparison).

Conditions (each alone, and `all` = every perturbation together, with friction x1.5 since the
two friction scales exclude each other; `nominal` = none):
  friction_0.5, friction_1.5  geom_friction (sliding, torsional, rolling) of the peg geom and of
                              every hole-block geom scaled by 0.5 / 1.5. MuJoCo combines the two
                              geoms' friction by max, so both sides are scaled.
  ft_bias                     +0.5 N added to each force axis (f_x, f_y, f_z) of the wrench the
                              robot reports (a sensor offset left after taring); the physics and
                              the logged contact forces are unchanged.
  latency                     10 ms (one command period) action latency: `LatentRobot` applies
                              each command one tick late; the first tick holds the reset
                              equilibrium (the tip where the episode starts, zero velocity).
  franky_fr3                  not a perturbation: the other robot. The trial runs over
                              libfranka's protocol on franky-sim's FR3 (FrankyRobot, franky's
                              Cartesian impedance; parl.deploy.franky_cell), trained on parl's
                              Panda, on the episode the nominal trial draws, judged by the task's
                              own per-tick rule at 1 kHz (parl.replay.cell_trial), under the
                              nominal trial's speed and lead limits (parl's simulated cell's, not
                              the cell's cautious 5 cm/s, which slows VICES on either robot).
                              Peg-in-hole and surface following (the tasks the cell builds). Needs the [robot]
                              extra; one trial at a time (one server on 127.0.0.1), about 2.5x
                              real time on a loaded 2-core machine.
  franky_fr3_frictionless     franky_fr3 with the FR3 model's joint Coulomb friction removed
                              (frictionloss 0.25-1.14 N m per joint in franky-sim's MJCF; parl's
                              Panda has none): a diagnostic that isolates the friction's share
                              of the transfer gap.
  cell_limits                 parl's Panda under the FR3 cell's cautious reference limits
                              (5 cm/s, 15 mm lead; parl.deploy.safety.SPEED_LIMITS) instead of
                              the simulated cell's (25 cm/s, 50 mm), which every other condition
                              runs under: what the envelope alone does to an interface trained
                              without a speed bound. Not part of `all`.
  tilt                        hole block tilted 1 degree about the world x axis (its mocap quat,
                              set through the model's body_quat, which mj_resetData copies into
                              mocap_quat each reset), rotating about the centre of the opening.
                              Success is still judged at the untilted goal (the tilted axis is
                              0.35 mm away at the 20 mm goal depth, inside the 2.8 mm tolerance).

Grid: the paper's real-robot experiment varies the robot's *start* offset with the hole fixed.
The simulator's start posture is solved once for the nominal hole (PegInHoleSim.q_start), so a
start offset s is realised as the hole moved by -s: the peg-to-hole geometry is the same, the
workspace box stays around the nominal hole (as in training), and the arm posture at the start is
the nominal one (a real start offset changes the posture slightly). Offsets are an n x n grid over
+-max|eval.grid_mm| (n = --grid; 3 gives the paper's 3x3 grid of +-50 mm; 1 gives the centre only),
one trial per offset. Each trial k uses seed --seed + k for the sim (goal-estimate error drawn
from Table I, F/T noise); the same k and seed in every condition.

Observation order: runs trained before commit ba2bd80 (e.g. one started before 18:17 on
2026-12-13) saw their observation entries sorted by key name; pass --obs-order sorted for them
(`SortedObsPolicy`). Without it such a policy gets permuted inputs and fails everywhere.

Per trial: final distance (m), peak force (N, the measured force with Table I noise, without the
injected bias; peak_force_true: noise-free), completion time (s, NaN unless successful), success,
and the task's own record (Task.episode_record: surface following's path_progress,
band_path_fraction, band_time_fraction; none for peg-in-hole). A command the runtime's SafetyLimits reject
ends the trial as a failure ("safety stop" in sim_error), as a real adapter would stop the robot.
Outputs under --out (default <run dir>/transfer): trials.csv, summary.csv (per-condition success
rate and means) and summary.md (markdown tables), also printed.
"""
from __future__ import annotations

import argparse
import csv
import math
import multiprocessing as mp
import sys
import time
from pathlib import Path

import mujoco
import numpy as np
import torch
from omegaconf import OmegaConf

from parl import code_trust
from parl.config import env_kwargs, upgrade_config
from parl.deploy.franky_cell import LAYOUTS
from parl.deploy.robot import RobotState
from parl.deploy.runtime import PolicyRuntime, load_spec, run_robot_episode
from parl.deploy.safety import with_speed_limits
from parl.deploy.sim_robot import SimRobot
from parl.evaluation.registry import aggregate, episode_metrics
from parl.export import export
from parl.replay.cell_trial import run_franky_trial, task_record
from parl.report.best import best_run_dir
from parl.report.load import ReportError
from parl.training.checkpoint import read_checkpoint

PERTURBATIONS = ("friction_0.5", "friction_1.5", "ft_bias", "latency", "tilt")
# franky_fr3: the other robot -- the same trial over libfranka's protocol on franky-sim's FR3
# (parl.deploy.franky_cell, run_franky_trial); not part of `all` (it replaces the simulator).
# franky_fr3_frictionless: the same with the FR3 model's joint friction removed (a diagnostic).
FR3_CONDITIONS = {"franky_fr3": 1.0, "franky_fr3_frictionless": 0.0}     # -> the joint friction scale
# cell_limits: parl's Panda under the FR3 cell's cautious speed and lead limits (the envelope, not
# the robot: every other condition runs under the simulated cell's); not part of `all` either.
CONDITIONS = ("nominal",) + PERTURBATIONS + ("all", "cell_limits") + tuple(FR3_CONDITIONS)
FT_BIAS_N = 0.5
BASE_SEED = 12345     # trial k's seed is BASE_SEED + k (--seed)
TILT_DEG = 1.0
TRIAL_COLUMNS = ["condition", "trial", "start_dx_mm", "start_dy_mm", "seed", "success", "final_distance",
                 "peak_force", "peak_force_true", "completion_time", "sim_time", "sim_error"]


def refused_conditions(conditions, task_name: str) -> list[str]:
    """The conditions task `task_name` cannot run: the hole block's tilt (tilt, all) on a task
    other than peg-in-hole; the FR3 trial on a task the franky-sim cell does not build
    (parl.deploy.franky_cell.LAYOUTS)."""
    return [c for c in conditions
            if (c in FR3_CONDITIONS and task_name not in LAYOUTS)
            or (task_name != "peg_in_hole" and perturbations_of(c)["tilt_deg"])]


def perturbations_of(condition: str) -> dict:
    """The perturbation settings of a condition name."""
    if condition not in CONDITIONS:
        raise ValueError(f"condition {condition!r}: allowed: {', '.join(CONDITIONS)}")
    names = PERTURBATIONS if condition == "all" else (condition,) if condition in PERTURBATIONS else ()
    p = {"friction": 1.0, "ft_bias": 0.0, "latency_ticks": 0, "tilt_deg": 0.0,
         "robot": "franky_fr3" if condition in FR3_CONDITIONS else "sim",
         "limits": "cell" if condition == "cell_limits" else "simulation"}
    if condition in FR3_CONDITIONS:
        p["joint_friction"] = FR3_CONDITIONS[condition]
    for n in names:
        if n.startswith("friction_"):
            # `all` cannot have both friction scales: it takes x1.5 (more friction, more jamming).
            p["friction"] = float(n.split("_")[1]) if condition != "all" else 1.5
        elif n == "ft_bias":
            p["ft_bias"] = FT_BIAS_N
        elif n == "latency":
            p["latency_ticks"] = 1
        elif n == "tilt":
            p["tilt_deg"] = TILT_DEG
    return p


class BiasedRobot:
    """Adds a constant bias to the wrench the robot reports."""

    def __init__(self, robot, bias):
        self.robot = robot
        self.bias = np.asarray(bias, dtype=float)

    def read_state(self) -> RobotState:
        s = self.robot.read_state()
        return RobotState(time=s.time, tip_pos=s.tip_pos, tip_vel=s.tip_vel, wrench=s.wrench + self.bias)

    def command(self, *args, **kw) -> None:
        self.robot.command(*args, **kw)


class LatentRobot:
    """Applies every command `ticks` command periods late (a FIFO); until the first command arrives
    the robot keeps the equilibrium it starts with (the tip at the first read, zero velocity)."""

    def __init__(self, robot, ticks: int = 1):
        self.robot = robot
        self.ticks = int(ticks)
        self.queue: list = []

    def read_state(self) -> RobotState:
        s = self.robot.read_state()
        if not self.queue and self.ticks > 0:   # episode start: the reset equilibrium
            self.queue = [((s.tip_pos.copy(), np.zeros(3)), {})] * self.ticks
        return s

    def command(self, x_d, xdot_d, stiffness=None, damping=None) -> None:
        self.queue.append(((np.array(x_d, float), np.array(xdot_d, float)), {"stiffness": stiffness, "damping": damping}))
        args, kw = self.queue.pop(0)
        self.robot.command(*args, **kw)


def perturb_sim(robot, p: dict) -> None:
    """Scale the contact friction and tilt the hole of a SimRobot's model (persistent across resets)."""
    m = robot.sim.m
    peg = (m.geom_contype == 2)          # class "peg" (assets/peg_in_hole.xml)
    env = (m.geom_conaffinity == 2)      # class "env": the hole block
    sel = peg | env
    if not sel.any() or not peg.any() or not env.any():
        raise RuntimeError("transfer: no peg/env contact geoms found in the scene")
    m.geom_friction[sel] *= float(p["friction"])
    if p["tilt_deg"]:
        q = np.zeros(4)
        mujoco.mju_axisAngle2Quat(q, np.array([1.0, 0.0, 0.0]), math.radians(p["tilt_deg"]))
        hole = m.body("hole").id
        m.body_quat[hole] = q


def grid_offsets(n: int, half_range_mm: float) -> list[tuple[float, float]]:
    vals = [0.0] if n == 1 else list(np.linspace(-half_range_mm, half_range_mm, n))
    return [(float(x), float(y)) for x in vals for y in vals]


class SortedObsPolicy:
    """For checkpoints trained before commit ba2bd80: the training env then concatenated the
    observation with TorchRL's CatTensors, which sorts its keys by name (sort=True), so those
    policies take the entries in sorted-key order (APF: apf_offsets, goal_rel, wrench), while
    policy.json / the runtime now lay them out in obs_keys order. This permutes the runtime's
    observation into the sorted layout before the exported network sees it."""

    def __init__(self, policy, keys, dims):
        off, o = {}, 0
        for k in keys:
            off[k], o = o, o + dims[k]
        self.perm = torch.tensor([i for k in sorted(keys) for i in range(off[k], off[k] + dims[k])])
        self.policy = policy

    def __call__(self, obs):
        return self.policy(obs[..., self.perm])


def run_trial(art, task, gains, p: dict, start_mm, seed: int, sorted_obs: bool = False) -> dict:
    if p.get("robot") == "franky_fr3":
        wrap = (lambda rt: SortedObsPolicy(rt.policy, rt.obs_keys, rt.obs_dims)) if sorted_obs else None
        return run_franky_trial(art, task, gains, start_mm, seed, wrap, joint_friction=p["joint_friction"],
                                limits=p["limits"])

    # the robot follows the policy's target integration rule (policy.json reference.integration)
    integration = load_spec(art)["reference"].get("integration", "update")
    sim_robot = SimRobot(task, gains, seed=seed, integration=integration)
    perturb_sim(sim_robot, p)
    # the start offset as the task's own grid position (peg-in-hole: the hole moves by -start)
    sim_robot.reset(**sim_robot.sim.task.grid_episode(-np.asarray(start_mm, float) / 1000.0))
    if p["tilt_deg"]:
        hole = sim_robot.sim.m.body("hole")
        assert np.allclose(sim_robot.sim.d.mocap_quat[hole.mocapid[0]], sim_robot.sim.m.body_quat[hole.id])
    robot = sim_robot
    if p["ft_bias"]:
        robot = BiasedRobot(robot, [p["ft_bias"]] * 3 + [0.0] * 3)
    if p["latency_ticks"]:
        robot = LatentRobot(robot, p["latency_ticks"])
    rt = PolicyRuntime(art, sim_robot.goal_hat, safety=with_speed_limits(sim_robot.safety, p["limits"]),
                       workspace_origin=sim_robot.nominal_hole_top)
    if sorted_obs:
        rt.policy = SortedObsPolicy(rt.policy, rt.obs_keys, rt.obs_dims)
    max_ticks = sim_robot.sim.max_ticks // sim_robot.steps_per_command + 2
    stop = ""
    try:
        run_robot_episode(robot, rt, max_ticks, done=lambda: sim_robot.done)
    except RuntimeError as e:    # a command violating the safety bounds: a real adapter stops the robot here
        stop = f"safety stop: {e}"
    s = sim_robot.sim
    tr = sim_robot.trajectory()
    mtr = episode_metrics(tr, s.goal, s.success, dt=s.dt, success_time=s.success_time)
    return {"seed": seed, "success": int(mtr["success"]), "final_distance": mtr["final_distance"],
            "peak_force": mtr["peak_force"], "peak_force_true": mtr["peak_force_true"],
            "completion_time": mtr["completion_time"], "sim_time": round(s.tick * s.dt, 3),
            "sim_error": stop or sim_robot.result.sim_error, **task_record(s.task)}


def _job(args):
    art, task, gains, cond, k, start, seed, sorted_obs = args
    torch.set_num_threads(1)
    r = run_trial(art, task, gains, perturbations_of(cond), start, seed, sorted_obs)
    return {"condition": cond, "trial": k, "start_dx_mm": start[0], "start_dy_mm": start[1], **r}


def record_columns(rows: list[dict]) -> list[str]:
    """The trials' columns beyond TRIAL_COLUMNS: the task's own record (Task.episode_record)."""
    return [k for k in (rows[0] if rows else {}) if k not in TRIAL_COLUMNS]


def summarize(rows: list[dict], conditions) -> list[dict]:
    """One row per condition: its trials aggregated as an evaluation is (parl.evaluation.metrics.
    aggregate: means over all trials, completion time over the successful ones)."""
    out = []
    extra = record_columns(rows)
    for c in conditions:
        rs = [r for r in rows if r["condition"] == c]
        agg = aggregate(rs)
        out.append({"condition": c, "trials": agg["n_episodes"], "success_rate": agg["success_rate"],
                    "final_distance_mm": 1000 * agg["final_distance"], "peak_force": agg["peak_force"],
                    "completion_time": agg["completion_time"],
                    **{k: float(np.mean([r[k] for r in rs])) for k in extra}})
    return out


def _fmt(v) -> str:
    if isinstance(v, float):
        return "nan" if math.isnan(v) else f"{v:.4g}"
    return str(v)


def markdown(rows: list[dict], summary: list[dict]) -> str:
    def table(rs, cols):
        lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
        lines += ["| " + " | ".join(_fmt(r[c]) for c in cols) + " |" for r in rs]
        return "\n".join(lines)
    per = [dict(r, final_distance_mm=1000 * r["final_distance"]) for r in rows]
    return ("## Per condition\n\n" + table(summary, list(summary[0])) + "\n\n"
            "(final_distance_mm, peak_force in N and completion_time in s are means; completion time over successes)\n\n"
            "## Per trial\n\n" + table(per, ["condition", "trial", "start_dx_mm", "start_dy_mm", "success",
                                           "final_distance_mm", "peak_force", "completion_time"]
                                         + record_columns(rows) + ["sim_error"]) + "\n")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m parl.replay.transfer", description=__doc__.split("\n\n")[0])
    ap.add_argument("run_dir", help="a training run dir, or (with --action) a sweep dir")
    ap.add_argument("--action", default=None,
                    help="run_dir is a sweep: use this method's best run there (highest eval success of its best "
                         "checkpoint, then lower final distance)")
    ap.add_argument("--checkpoint", default="best", choices=["best", "last"])
    ap.add_argument("--artifact", default=None,
                    help="run this exported policy dir (policy.json + policy.safetensors) instead of exporting a "
                         "checkpoint; run_dir then needs only its config.yaml (a committed run record)")
    ap.add_argument("--out", default=None, help="output directory (default: <run dir>/transfer)")
    ap.add_argument("--conditions", default=",".join(CONDITIONS), help=f"comma-separated subset of {','.join(CONDITIONS)}")
    ap.add_argument("--grid", type=int, default=3, help="start offsets per axis (n x n grid; 1: centre only)")
    ap.add_argument("--seed", type=int, default=BASE_SEED, help="base seed; trial k uses seed + k in every condition")
    ap.add_argument("--workers", type=int, default=1, help="processes running trials in parallel")
    ap.add_argument("--obs-order", choices=["keys", "sorted"], default="keys",
                    help="keys: policy.json order (runs trained since commit ba2bd80); sorted: the name-sorted "
                         "order of older runs (SortedObsPolicy)")
    code_trust.add_argument(ap)
    a = ap.parse_args(argv)
    code_trust.apply_arguments(a)

    conds = [c.strip() for c in a.conditions.split(",") if c.strip()]
    try:
        for c in conds:
            perturbations_of(c)
        if a.grid < 1:
            raise ValueError(f"--grid={a.grid}: must be >= 1")
        run_dir = Path(a.run_dir)
        if a.action is not None:
            run_dir, best = best_run_dir([run_dir], a.action)
            print(f"parl.replay.transfer: best {a.action} run: {run_dir} (eval success {best['success_rate']:.3f}, "
                  f"final distance {1000 * best['final_distance']:.1f} mm at step {best['step']})", file=sys.stderr)
        out = Path(a.out) if a.out else run_dir / "transfer"
        if a.artifact is not None:
            cfg, art = upgrade_config(OmegaConf.load(run_dir / "config.yaml")), Path(a.artifact)
            if not (art / "policy.json").is_file():
                raise FileNotFoundError(f"--artifact={art}: no policy.json there (a parl.export output dir)")
        else:
            cfg, _, _ = read_checkpoint(run_dir, a.checkpoint)
            art = export(run_dir, a.checkpoint, out / f"export_{a.checkpoint}")
    except (FileNotFoundError, KeyError, ValueError, RuntimeError, ReportError) as e:
        print(f"parl.replay.transfer: {e}", file=sys.stderr)
        return 2
    kw = env_kwargs(cfg)
    name = OmegaConf.select(cfg, "env.task.name", default="peg_in_hole")
    refused = refused_conditions(conds, name)
    if refused:
        print(f"parl.replay.transfer: --conditions {','.join(refused)}: not for task {name!r} (the hole's tilt is "
              f"peg-in-hole's; the FR3 cell builds {' and '.join(LAYOUTS)}); it allows: "
              f"{','.join(c for c in CONDITIONS if not refused_conditions([c], name))}", file=sys.stderr)
        return 2
    half = max(abs(float(x)) for x in cfg.eval.grid_mm)
    starts = grid_offsets(a.grid, half)
    jobs = [(str(art), kw["task"], kw["gains"], c, k, s, a.seed + k, a.obs_order == "sorted")
            for c in conds for k, s in enumerate(starts)]
    t0 = time.perf_counter()
    on_cell = [j for j in jobs if j[3] in FR3_CONDITIONS]    # one franky-sim server at a time: serial
    jobs = [j for j in jobs if j[3] not in FR3_CONDITIONS]
    if a.workers > 1 and jobs:
        with mp.get_context("spawn").Pool(a.workers) as pool:
            rows = pool.map(_job, jobs, chunksize=1)
    else:
        rows = [_job(j) for j in jobs]
    rows += [_job(j) for j in on_cell]
    summary = summarize(rows, conds)
    out.mkdir(parents=True, exist_ok=True)
    # the task's own record (surface following: progress, band fractions) after the common columns
    columns = TRIAL_COLUMNS + record_columns(rows)
    for name, rs, cols in (("trials.csv", rows, columns), ("summary.csv", summary, list(summary[0]))):
        with open(out / name, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=cols)
            w.writeheader()
            w.writerows(rs)
    what = f"policy {a.artifact}" if a.artifact else a.checkpoint
    md = (f"# Sim-to-sim transfer: {run_dir} [{what}]\n\n{len(starts)} start offsets per condition "
          f"(grid {a.grid}x{a.grid}, +-{half:g} mm), 1 trial each, seeds {a.seed}+k, observation order {a.obs_order}; "
          f"{time.perf_counter() - t0:.0f} s wall.\n\n" + markdown(rows, summary))
    (out / "summary.md").write_text(md)
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
