"""Scripted sanity policies for the peg-in-hole env (and any task: `run_grid(task=)`, `--task`), and a
3x3 grid evaluation of hole offsets (a task's grid positions: its grid_episode).

Hand-written controllers, each driving the real TorchRL env through its normalized action
(the same path a learned policy takes), each a ScriptedPolicy registered under its name
(`@register(name)`; `make_policy(name)` builds it with its defaults, `--policy name` runs it; a
policy from outside parl registers the same way from its own module):

* ``apf``: a hand-set potential field. One linear attractor (weight 0.5), both Gaussian
  attractors switched off (weight 0), mapped to the normalized action with the interface's
  ``encode``. The field is re-set at every decision (2 s) from the observed goal-relative
  position.
* ``tcp_vel``: v = sat_{v_max}(k * (target - tip)) from the observed goal-relative position,
  mapped with the interface's ``encode`` (the bounded reference enforces ||v|| <= v_max again).
* ``tcp_pose``: the increment delta = T * sat_{speed}(k * (target - tip)), clipped to the
  interface's +-2 mm, with T the 16 ms decision and speed 0.03 m/s (the same pace as the other
  two, well inside TCP-Pose's own 0.125 m/s per component). The increments move the impedance
  target, so the target leads the lagging tip: a P law on the tip through an integrator, stable
  and slightly underdamped at k = 6 /s with the 1000 N/m controller. ``tcp_pose_full`` drops the
  0.03 m/s pace and uses TCP-Pose's whole +-2 mm per decision (up to 0.125 m/s per component):
  what its own bounds allow and PA-RL's bounded reference took away (0.48 mm per decision).
* ``apf_hover``: ``apf``'s field held 15 mm above the estimated goal for the whole episode (a
  policy that stays in the air; surface following's sanity check).
* ``tcp_vel_force``: TCP-Vel with an admittance on the measured force along the tool for the
  vertical velocity and ``tcp_vel``'s law in x, y (surface following: it presses with 9 N wherever
  the surface is; no approach waypoint).

All others go through an approach waypoint: the target (the linear attractor's offset for ``apf``) sits
``approach_height`` above the estimated goal until the tip is within ``lateral_tol`` of the
estimated hole axis, then at the estimated goal itself. A straight line from the start pose to a
goal 50 mm to the side runs into the block's top surface, and with friction 0.3 the peg then
stalls about mu * goal_depth ~ 6-7 mm from the hole axis (the pull towards a goal below the surface
is mostly normal to it). The ``*_direct`` variants keep the target at the estimated goal from the
start (approach_height = 0) and show that failure.

Each episode also reports the paper's motion metrics at 1 kHz (parl.evaluation.metrics: peak
measured force, D_tau, A_RMS) and the largest per-tick step of the impedance target x_d.
``--reference-bounds shared`` routes the interface through PA-RL's bounded reference (the
``shared_reference`` ablation) and ``--integration update`` makes the target jump once per
reference update (protocol v1), so protocol versions can be compared on one grid.

CLI::

    python -m parl.replay.scripted --policy apf|tcp_vel|tcp_pose|tcp_pose_full|apf_direct|tcp_vel_direct|... \
        --estimate-error-std 0.0015 --trials 3 [--seed 0] [--frozen-noise] \
        [--reference-bounds paper|shared] [--integration tick|update] [--task peg_in_hole|surface_following|...]
"""
from __future__ import annotations

import abc
import argparse
import dataclasses
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from torchrl.envs.utils import step_mdp

from parl.config import compose, task_config, task_type
from parl.control.apf import APFParams
from parl.control.reference import ReferenceBounds, sat_norm
from parl.envs.factory import make_env
from parl.evaluation.registry import episode_metrics
from parl.paths import CONF_DIR
from parl.plugins import Registry
from parl.tasks.peg_in_hole import TaskConfig
from parl.tasks.registry import DEFAULT_TASK

GRID_MM = (-50.0, 0.0, 50.0)
# name -> class, in registration order: the `--policy` choices (register, make_policy)
SCRIPTED: dict[str, type["ScriptedPolicy"]] = {}
_PLUGINS = Registry("policy", "scripted policy",
                    lambda obj: isinstance(obj, type) and issubclass(obj, ScriptedPolicy),
                    "a subclass of parl.replay.scripted.ScriptedPolicy", SCRIPTED, named_only=True)


def register(name: str):
    """Class decorator: `make_policy(name)` (and `--policy name`) builds the class with its
    defaults. parl's own policies register below; one from outside registers from its own module,
    imported before make_policy or main is called. TypeError for a class that is no ScriptedPolicy;
    ValueError for a name another class has."""
    def deco(cls):
        if not _PLUGINS.accepts(cls):
            raise TypeError(f"register({name!r}): {cls!r} is not {_PLUGINS.requirement}")
        return _PLUGINS.add(name, cls)
    return deco


def make_policy(name: str) -> "ScriptedPolicy":
    """The scripted policy registered as `name`, with its defaults; ValueError naming the
    registered names for an unknown one."""
    return _PLUGINS.get(name)()


class ScriptedPolicy(abc.ABC):
    """Base: maps the env's (unbatched) tensordict to a normalized action tensor."""

    action: str = ""

    def __init__(self, approach_height: float = 0.025, lateral_tol: float = 0.001):
        if not (np.isfinite(approach_height) and approach_height >= 0):
            raise ValueError(f"approach_height={approach_height}: must be finite and >= 0 (m)")
        if not (np.isfinite(lateral_tol) and lateral_tol > 0):
            raise ValueError(f"lateral_tol={lateral_tol}: must be finite and > 0 (m)")
        self.approach_height = float(approach_height)
        self.lateral_tol = float(lateral_tol)
        self.descending = False
        self.env = None

    def reset(self, env) -> None:
        """Start of an episode on `env` (the TransformedEnv from make_env)."""
        self.env = env
        self.descending = self.approach_height == 0.0

    def goal_rel(self, td) -> np.ndarray:
        """Observed estimated-goal minus tip, metres (undoing the observation scaling)."""
        return td["goal_rel"].numpy().astype(np.float64) * self.env.base_env.obs_scale.length

    def target_rel(self, td) -> np.ndarray:
        """Current target minus tip (m): the approach waypoint, then the estimated goal."""
        g = self.goal_rel(td)
        if not self.descending and np.hypot(g[0], g[1]) <= self.lateral_tol:
            self.descending = True
        return g if self.descending else g + np.array([0.0, 0.0, self.approach_height])

    @abc.abstractmethod
    def __call__(self, td):
        """Write the normalized action for the observation in `td` (TorchRL policy call)."""


@register("apf")
class ScriptedAPF(ScriptedPolicy):
    """Linear attractor at the waypoint (offset relative to the estimated goal), Gaussians off."""

    action = "apf"

    def __init__(self, linear_weight: float = 0.5, **kw):
        super().__init__(**kw)
        self.linear_weight = float(linear_weight)

    def params(self, offset: np.ndarray):
        dec = self.env.base_env.interface.decoder
        n = dec.num_gaussians
        offsets = np.zeros((n + 1, 3))
        offsets[0] = offset
        sig = 0.5 * (dec.low[4 * (n + 1):] + dec.high[4 * (n + 1):])   # irrelevant with weight 0
        return APFParams(offsets=offsets, weights=np.r_[self.linear_weight, np.zeros(n)], sigmas=sig)

    def __call__(self, td):
        self.target_rel(td)   # updates the phase from the observation
        offset = np.zeros(3) if self.descending else np.array([0.0, 0.0, self.approach_height])
        a = self.env.base_env.interface.decoder.encode(self.params(offset))
        return torch.as_tensor(a, dtype=torch.float32)


@register("tcp_vel")
class ScriptedTCPVel(ScriptedPolicy):
    """Proportional velocity towards the waypoint, saturated to the interface's norm bound."""

    action = "tcp_vel"

    def __init__(self, gain: float = 6.0, **kw):
        super().__init__(**kw)
        if not (np.isfinite(gain) and gain > 0):
            raise ValueError(f"gain={gain}: must be finite and > 0 (1/s)")
        self.gain = float(gain)

    def __call__(self, td):
        base = self.env.base_env
        v = sat_norm(self.gain * self.target_rel(td), base.bounds.v_max)
        return torch.as_tensor(base.interface.encode(v), dtype=torch.float32)


@register("tcp_pose")
class ScriptedTCPPose(ScriptedPolicy):
    """Target increment towards the waypoint: T * sat_speed(gain * (target - tip)), clipped to
    +-2 mm (speed None: no pace of its own, only the clip)."""

    action = "tcp_pose"

    def __init__(self, gain: float = 6.0, speed: float | None = 0.03, **kw):
        super().__init__(**kw)
        for name, v, unit in (("gain", gain, "1/s"), ("speed", 1.0 if speed is None else speed, "m/s")):
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name}={v}: must be finite and > 0 ({unit})")
        self.gain = float(gain)
        self.speed = float("inf") if speed is None else float(speed)

    def __call__(self, td):
        itf = self.env.base_env.interface
        delta = itf.decision_period * sat_norm(self.gain * self.target_rel(td), self.speed)
        return torch.as_tensor(itf.encode(np.clip(delta, itf.low, itf.high)), dtype=torch.float32)


@register("tcp_pose_full")
class ScriptedTCPPoseFull(ScriptedTCPPose):
    """``tcp_pose`` without a pace of its own: TCP-Pose's whole +-2 mm per decision."""

    def __init__(self, speed: float | None = None, **kw):
        super().__init__(speed=speed, **kw)


@register("apf_direct")
class ScriptedAPFDirect(ScriptedAPF):
    """``apf`` with its attractor at the estimated goal from the start (no approach waypoint)."""

    def __init__(self, approach_height: float = 0.0, **kw):
        super().__init__(approach_height=approach_height, **kw)


@register("tcp_vel_direct")
class ScriptedTCPVelDirect(ScriptedTCPVel):
    """``tcp_vel`` towards the estimated goal from the start (no approach waypoint)."""

    def __init__(self, approach_height: float = 0.0, **kw):
        super().__init__(approach_height=approach_height, **kw)


@register("apf_hover")
class ScriptedAPFHover(ScriptedAPF):
    """The linear attractor held approach_height (15 mm) above the estimated goal for the whole
    episode: it never descends (a policy that stays in the air)."""

    def __init__(self, approach_height: float = 0.015, **kw):
        super().__init__(approach_height=approach_height, **kw)

    def target_rel(self, td) -> np.ndarray:
        return self.goal_rel(td) + np.array([0.0, 0.0, self.approach_height])


@register("tcp_vel_force")
class ScriptedTCPVelForce(ScriptedPolicy):
    """Force-controlled velocity for a task whose goal lies below a surface: v_z = admittance (f_z -
    force) from the measured force along the tool (+f_z: the push), saturated to v_max first, and
    v_x,y = gain (target - tip)_x,y saturated to what v_max leaves. It presses with `force` N
    wherever the surface is (force time constant 1 / (K admittance) = 0.25 s at K = 1000 N/m)."""

    action = "tcp_vel"

    def __init__(self, force: float = 9.0, gain: float = 6.0, admittance: float = 0.004, **kw):
        super().__init__(approach_height=0.0, **kw)
        for name, v, unit in (("force", force, "N"), ("gain", gain, "1/s"), ("admittance", admittance, "m/s/N")):
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name}={v}: must be finite and > 0 ({unit})")
        self.force, self.gain, self.admittance = float(force), float(gain), float(admittance)

    def __call__(self, td):
        base = self.env.base_env
        f_z = float(td["wrench"][2]) * base.obs_scale.force
        g = self.target_rel(td)
        v_max = base.bounds.v_max
        v_z = float(np.clip(self.admittance * (f_z - self.force), -v_max, v_max))
        v_xy = sat_norm(self.gain * g[:2], np.sqrt(max(v_max * v_max - v_z * v_z, 0.0)))
        return torch.as_tensor(base.interface.encode(np.r_[v_xy, v_z]), dtype=torch.float32)


@dataclass
class EpisodeResult:
    hole_offset_mm: tuple[float, float]
    trial: int
    estimate_error_mm: tuple[float, float]
    success: bool
    success_time: float | None   # s, simulated
    sim_time: float              # s, simulated
    final_distance_mm: float
    decisions: int
    sim_error: bool
    peak_force: float = float("nan")         # N, max ||measured force|| (Table I noise)
    torque_variation: float = float("nan")   # N m, D_tau at 1 kHz
    rms_acceleration: float = float("nan")   # m/s^2, A_RMS at 1 kHz
    max_target_step_mm: float = float("nan")  # largest per-tick step of the impedance target x_d
    metrics: dict = field(default_factory=dict)  # every registered metric of the episode (a task's own included)


def run_scripted_episode(env, policy: ScriptedPolicy, hole_offset=None, estimate_error=None, **episode) -> dict:
    """One episode on `env` with the hole at `hole_offset` (m, x-y) and goal estimate error (m);
    `episode`: any other reset keywords of the env's task (for another task, its own instead of
    hole_offset). The result's "metrics" has every registered metric of the episode."""
    base = env.base_env
    if hole_offset is not None:
        episode["hole_offset"] = hole_offset
    if estimate_error is not None:
        episode["estimate_error"] = estimate_error
    td = env.reset(**episode)
    policy.reset(env)
    n, sim_error = 0, False
    while True:
        td.set("action", policy(td))
        td = env.step(td)
        n += 1
        nxt = td.get("next")
        sim_error = sim_error or bool(nxt.get("sim_error").item())
        if bool(nxt.get("done").item()):
            break
        td = step_mdp(td)

    s = base.sim
    tr = base.episode_trajectory()
    m = episode_metrics(tr, tr["goal"], tr["success"], dt=s.dt, success_time=tr["success_time"])
    step = np.linalg.norm(np.diff(tr["x_d"], axis=0), axis=1)
    return dict(success=bool(s.success), success_time=s.success_time, sim_time=s.tick * s.dt,
                final_distance=s.distance(), decisions=n, sim_error=sim_error, peak_force=m["peak_force"],
                torque_variation=m["torque_variation"], rms_acceleration=m["rms_acceleration"],
                max_target_step_mm=float(step.max() * 1e3) if step.size else 0.0, metrics=m)


def run_grid(policy_name: str, estimate_error_std: float = 0.0, trials: int = 1, seed: int = 0,
             frozen_noise: bool = False, grid_mm=GRID_MM, reference_bounds: str = "paper",
             integration: str = "tick", task=None) -> list[EpisodeResult]:
    """The 3x3 grid of hole offsets (x, y in grid_mm), `trials` episodes per cell, through the real env.

    Each episode's goal-estimate error is drawn N(0, estimate_error_std) per horizontal axis from a
    generator seeded with `seed` (so runs are reproducible). The task otherwise uses the Table I
    defaults: observation and F/T noise on, unless `frozen_noise` (then the estimate error must be 0).
    reference_bounds: "paper" (each interface its own bounds) or "shared" (PA-RL's bounded
    reference for every interface); integration: "tick" or "update" (env.bounds.integration).
    task: another task's config dataclass (or Task) instead of peg-in-hole's; its own fields then
    set the noise (estimate_error_std and frozen_noise still draw and check the estimate errors)
    and its grid_episode says what a grid position means.
    """
    if reference_bounds not in ("paper", "shared"):
        raise ValueError(f"reference_bounds={reference_bounds!r}: allowed: paper, shared")

    if not (np.isfinite(estimate_error_std) and estimate_error_std >= 0):
        raise ValueError(f"estimate_error_std={estimate_error_std}: must be finite and >= 0 (m)")
    if int(trials) < 1:
        raise ValueError(f"trials={trials}: must be >= 1")
    if frozen_noise and estimate_error_std > 0:
        raise ValueError("frozen_noise=True runs without estimation error; use estimate_error_std=0")
    policy = make_policy(policy_name)
    if task is None:
        task = TaskConfig(goal_estimate_std=float(estimate_error_std), frozen_noise=bool(frozen_noise))
    kw = {"reference_bounds": ["v_max", "l_max"]} if reference_bounds == "shared" else {}
    env = make_env(policy.action, action_kwargs=kw, task=task, bounds=ReferenceBounds(integration=integration),
                   seed=seed)
    rng = np.random.default_rng(seed)
    out = []
    for x in grid_mm:
        for y in grid_mm:
            for k in range(int(trials)):
                err = rng.normal(0.0, estimate_error_std, size=2) if estimate_error_std > 0 else np.zeros(2)
                cell = env.base_env.task.grid_episode(np.array([x, y]) * 1e-3)
                r = run_scripted_episode(env, policy, estimate_error=err, **cell)
                out.append(EpisodeResult((float(x), float(y)), k, tuple(float(e) * 1e3 for e in err), r["success"],
                                         r["success_time"], r["sim_time"], r["final_distance"] * 1e3,
                                         r["decisions"], r["sim_error"], r["peak_force"], r["torque_variation"],
                                         r["rms_acceleration"], r["max_target_step_mm"], r["metrics"]))
    env.close()
    return out


def format_table(results: list[EpisodeResult], grid_mm=GRID_MM, clearance_mm: float | None = None,
                 task_metrics=()) -> str:
    """Success count per grid cell (rows: y from +50 to -50 mm; columns: x) and the overall rate;
    with clearance_mm (a task whose goal is reached through an opening that wide, radially), the
    success to expect of a controller that aims at the goal estimate; task_metrics: names of the
    task's own metrics (Task.metrics) whose means are added."""
    cell: dict[tuple[float, float], list[bool]] = {}
    for r in results:
        cell.setdefault(r.hole_offset_mm, []).append(r.success)
    xs = sorted(float(v) for v in grid_mm)
    lines = ["y \\ x [mm] " + "".join(f"{x:>10.0f}" for x in xs)]
    for y in sorted(xs, reverse=True):
        row = []
        for x in xs:
            s = cell.get((x, y), [])
            row.append(f"{sum(s)}/{len(s)}".rjust(10))
        lines.append(f"{y:>10.0f} " + "".join(row))
    n_ok = sum(r.success for r in results)
    lines.append(f"success rate: {n_ok}/{len(results)} = {n_ok / max(1, len(results)):.3f}")
    if clearance_mm is not None:
        within = sum(float(np.hypot(*r.estimate_error_mm)) < clearance_mm for r in results)
        lines.append(f"expected: about {within}/{len(results)}, the episodes whose goal-estimate error is within the "
                     f"{clearance_mm:g} mm radial clearance (a scripted controller aims at the estimate, "
                     "so it misses the opening by that error)")
    means = {k: np.mean([getattr(r, k) for r in results]) for k in
             ("final_distance_mm", "peak_force", "torque_variation", "rms_acceleration")}
    if np.isfinite(means["peak_force"]):
        lines.append(f"means: final distance {means['final_distance_mm']:.2f} mm, peak force "
                     f"{means['peak_force']:.2f} N, D_tau {means['torque_variation']:.5f} N m, "
                     f"A_RMS {means['rms_acceleration']:.4f} m/s^2; largest target step per tick "
                     f"{max(r.max_target_step_mm for r in results):.4f} mm")
    if task_metrics:
        lines.append("task metrics (means): " + ", ".join(
            f"{k} {np.mean([r.metrics[k] for r in results]):.3f}" for k in task_metrics))
    ok_t = [r.success_time for r in results if r.success]
    if ok_t:
        lines.append(f"mean success time: {np.mean(ok_t):.2f} s (simulated, incl. the hold)")
    fails = [r for r in results if not r.success]
    if fails:
        lines.append("failures: " + "; ".join(
            f"cell ({r.hole_offset_mm[0]:.0f},{r.hole_offset_mm[1]:.0f}) err ({r.estimate_error_mm[0]:+.2f},"
            f"{r.estimate_error_mm[1]:+.2f}) mm -> {r.final_distance_mm:.1f} mm from goal"
            + (" [sim error]" if r.sim_error else "") for r in fails))
    return "\n".join(lines)


def task_for_cli(name: str, estimate_error_std: float, frozen_noise: bool):
    """The config dataclass of conf/task/<name>.yaml with the CLI's noise (for peg_in_hole the
    config run_grid builds without one), its radial clearance in mm (None if it has none) and its
    own metrics' names."""
    cfg = compose([f"task={name}"], check=False)
    task = dataclasses.replace(task_config(cfg), goal_estimate_std=float(estimate_error_std),
                               frozen_noise=bool(frozen_noise))
    clearance = getattr(task, "radial_clearance", None)
    metrics = tuple(m.name for m in task_type(cfg).metrics)
    return task, (None if clearance is None else clearance * 1e3), metrics


def task_names() -> list[str]:
    """The task presets the CLI offers: the files of conf/task."""
    return sorted(f.stem for f in Path(CONF_DIR, "task").glob("*.yaml"))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m parl.replay.scripted", description=__doc__.split("\n\n")[0])
    p.add_argument("--policy", choices=tuple(SCRIPTED), default="apf")
    p.add_argument("--estimate-error-std", type=float, default=0.0, help="goal estimate error std per axis, m")
    p.add_argument("--trials", type=int, default=1, help="episodes per grid cell")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--frozen-noise", action="store_true", help="no observation/F-T noise (needs error std 0)")
    p.add_argument("--reference-bounds", choices=("paper", "shared"), default="paper",
                   help="paper: each interface its own bounds; shared: PA-RL's bounded reference for all")
    p.add_argument("--integration", choices=("tick", "update"), default="tick",
                   help="target integrated at every 1 ms tick, or one jump per reference update")

    p.add_argument("--task", choices=task_names(), default=DEFAULT_TASK,
                   help="the task (conf/task/<name>.yaml, its defaults; the noise flags above still apply)")
    args = p.parse_args(argv)
    t0 = time.perf_counter()
    try:
        task, clearance_mm, task_metrics = task_for_cli(args.task, args.estimate_error_std, args.frozen_noise)
        res = run_grid(args.policy, args.estimate_error_std, args.trials, args.seed, args.frozen_noise,
                       reference_bounds=args.reference_bounds, integration=args.integration, task=task)
    except ValueError as e:   # a field out of range, a grid outside the task's draws
        print(f"parl.replay.scripted: {e}", file=sys.stderr)
        return 2
    print(f"task={args.task} policy={args.policy} estimate_error_std={args.estimate_error_std * 1e3:.2f} mm "
          f"trials/cell={args.trials} seed={args.seed} noise={'off' if args.frozen_noise else 'on'} "
          f"reference_bounds={args.reference_bounds} integration={args.integration}")
    print(format_table(res, clearance_mm=clearance_mm, task_metrics=task_metrics))
    print(f"wall time: {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
