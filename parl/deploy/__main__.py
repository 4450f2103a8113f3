"""Run an exported policy on a Franka (or on franky-sim) over libfranka's protocol.

    python -m parl.deploy ARTIFACT --robot franky --host 172.16.0.2 --safety cell.json \\
        --goal X Y Z --tool 0 0 0.135 [--workspace-origin X Y Z] [--dry-run]

--dry-run connects, reads the state stream, and checks (one line each, exit 1 if any fails):
the stream advances and is finite; the robot reports no error and is not in Reflex; the peg
axis (the tool's z) points down in the task frame; the tip (EE pose * tool) lies inside the
runtime's workspace box (the cell's, tightened by the policy's); the policy's nominal gains are
within the cell's k_max / d_max (PolicyRuntime refuses otherwise). It commands nothing.

Without --dry-run it takes control (franky's Cartesian impedance at the current pose), runs up
to --episodes episodes of --seconds each through PolicyRuntime and writes each episode's
trajectory (npz, with the stop reason) to --out. Any stop -- a bound, an implausible or late
state, a robot fault, any error after control was taken, Ctrl-C -- holds the robot (FrankyRobot.hold)
and ends the run with its one-line reason and exit 1 (130 for Ctrl-C).

Time is the robot's: the runtime runs at FrankyRobot's control period (the contract's 10 ms), a
policy.json whose timing.command_period_s differs is refused before connecting, and --seconds is
converted to ticks with the robot's period.

The wrench: --wrench ext (a stock Franka's external-wrench estimate, K_F_ext_hat_K; a different
sensor from the paper's wrist F/T -- docs/deploy.md). franky-sim served by
`python -m parl.deploy.franky_cell` reports no wrench estimate (always 0).
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

from parl import code_trust
from parl.deploy import franky_robot
from parl.deploy.robot import COMMAND_PERIOD, SafetyStop
from parl.deploy.runtime import PolicyRuntime, check_robot, hold_robot, one_line, run_robot_episode
from parl.deploy.safety import load_safety


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m parl.deploy", description=__doc__.split("\n\n")[0])
    p.add_argument("artifact", help="an export dir (policy.json, policy.safetensors)")
    p.add_argument("--robot", choices=["franky"], required=True, help="the robot adapter (franky: a Franka via libfranka)")
    p.add_argument("--host", required=True, help="the robot's FCI address (franky-sim: 127.0.0.1)")
    p.add_argument("--safety", required=True, help="the cell's safety config, JSON (parl.deploy.safety)")
    p.add_argument("--goal", nargs=3, type=float, required=True, metavar=("X", "Y", "Z"),
                   help="the task's estimated goal in the task (base) frame, m (peg-in-hole: the insertion goal)")
    p.add_argument("--workspace-origin", nargs=3, type=float, default=None, metavar=("X", "Y", "Z"),
                   help="the task frame's origin the policy's workspace box is placed around (peg-in-hole: the "
                        "nominal hole top; default: the task's estimate from the goal, goal + goal_depth z)")
    p.add_argument("--tool", nargs=3, type=float, required=True, metavar=("X", "Y", "Z"),
                   help="the tool tip (peg tip) in franky's EE frame, m")
    p.add_argument("--wrench", choices=["ext"], default="ext", help="F/T source: ext = K_F_ext_hat_K")
    p.add_argument("--realtime", choices=["ignore", "enforce"], default="enforce",
                   help="libfranka's realtime setting: enforce on a PREEMPT_RT kernel, ignore elsewhere")
    p.add_argument("--dry-run", action="store_true", help="connect, read state, check frames and workspace; command nothing")
    p.add_argument("--episodes", type=int, default=1)
    p.add_argument("--seconds", type=float, default=20.0, help="episode length (robot clock)")
    p.add_argument("--out", default="deploy_out", help="where episode trajectories go")
    code_trust.add_argument(p)   # a task defined outside parl that policy.json names (task.cls)
    return p


def dry_run_checks(robot, runtime, samples: int = 20) -> list[tuple[bool, str]]:
    """(ok, one-line message) per check; reads `samples` states, commands nothing."""
    out = []
    states = []
    t_end = time.perf_counter() + 2.0
    while len(states) < samples and time.perf_counter() < t_end:
        s = robot.read_state()
        if not states or s.time > states[-1].time:
            states.append(s)
        time.sleep(0.002)
    ok = len(states) >= 2
    out.append((ok, f"state stream: {len(states)} distinct states in <= 2 s"
                + (f", robot clock {1e3 * (states[-1].time - states[0].time):.0f} ms" if ok else "")))
    try:
        for s in states:
            s.validated()
        out.append((True, "states finite and well-formed"))
    except ValueError as e:
        out.append((False, f"state: {e}"))
    fr = robot.frames()
    out.append((not fr["errors"] and "Reflex" not in fr["robot_mode"],
                f"robot mode {fr['robot_mode']}, errors: {fr['errors'] or 'none'}"))
    out.append((fr["peg_axis_down"] > 0.99, f"tool z axis . (-z of the task frame) = {fr['peg_axis_down']:.4f} "
                "(> 0.99: the peg points down)"))
    axes = getattr(robot, "sensor_axes", None)
    if axes is not None:
        # the wrench's axes (parl.deploy.sensor_frame): both sensors' z along the tool, the turn about it reported
        M = runtime.sensor_axes.T @ np.asarray(axes, dtype=float)
        turn = math.degrees(math.atan2(M[1, 0], M[0, 0]))
        out.append((M[2, 2] > 0.99, f"F/T axes: the robot's sensor z . the policy's = {M[2, 2]:.4f} (> 0.99: both along "
                    f"the tool); its wrench is turned {turn:+.1f} deg about the tool axis into the policy's axes"))
    tip = np.asarray(fr["tip_pos"])
    lim = runtime.limits
    out.append((lim.contains(tip), f"tip {np.round(tip, 4).tolist()} m (EE {np.round(fr['ee_pos'], 4).tolist()} + "
                f"tool {fr['tool']}) inside the workspace [{np.round(lim.ws_low, 4).tolist()}, "
                f"{np.round(lim.ws_high, 4).tolist()}]"))
    K, D = runtime.nominal_gains
    out.append((True, f"bounds: v_max {lim.v_max} m/s, l_max {lim.l_max} m, nominal K {K.tolist()} N/m, "
                f"D {np.round(D, 2).tolist()} N s/m (<= k_max {lim.k_max.tolist()}, d_max {lim.d_max.tolist()})"))
    return out


def run_episodes(robot, rt, episodes: int, seconds: float, out: Path) -> int:
    """`episodes` episodes of `seconds` (robot clock, converted with the robot's period) on a
    checked robot; exit status. Every exit after `robot.start()` -- a stop, any exception, Ctrl-C --
    holds the robot first and prints one line."""
    ticks = int(round(seconds / robot.command_period))
    started = False
    try:
        for ep in range(episodes):
            started = True            # before start(): a start that fails half-way is held too
            robot.start()
            rt.reset()
            log = run_robot_episode(robot, rt, ticks, trajectory_path=out / f"episode_{ep}.npz")
            robot.hold()
            print(f"parl.deploy: episode {ep}: {len(log['time'])} ticks, {rt.decisions} decisions -> {out / f'episode_{ep}.npz'}")
    except BaseException as e:   # noqa: BLE001 - every exit holds the robot
        held = hold_robot(robot) if started else ""
        if isinstance(e, KeyboardInterrupt):
            print(f"parl.deploy: interrupted; the robot was held{held}", file=sys.stderr)
            return 130
        if not isinstance(e, Exception):
            raise
        why = one_line(e) if isinstance(e, SafetyStop) else f"{type(e).__name__}: {one_line(e)}"
        print(f"parl.deploy: stopped: {why}; the robot was held{held}", file=sys.stderr)
        return 1
    return 0


def main(argv=None) -> int:
    a = _parser().parse_args(argv)
    code_trust.apply_arguments(a)
    if a.episodes < 1 or not (math.isfinite(a.seconds) and a.seconds > 0):
        print(f"parl.deploy: --episodes {a.episodes} --seconds {a.seconds}: allowed: episodes >= 1, "
              "seconds a finite number > 0", file=sys.stderr)
        return 2
    period = COMMAND_PERIOD      # FrankyRobot's control period: the runtime runs at it
    try:
        safety = load_safety(a.safety)
        rt = PolicyRuntime(a.artifact, a.goal, safety=safety, workspace_origin=a.workspace_origin,
                           command_period=period)
    except (FileNotFoundError, ValueError, TypeError) as e:
        print(f"parl.deploy: {one_line(e)}", file=sys.stderr)
        return 2
    print(f"parl.deploy: task {rt.task_name!r}, interface {rt.spec['interface']['name']!r}")
    for note in rt.notes:
        print(f"parl.deploy: note: {note}")
    try:
        robot = franky_robot.FrankyRobot(a.host, tool=a.tool, nominal_gains=rt.nominal_gains, realtime=a.realtime,
                                         state_timeout=safety.command_timeout, period=period)
    except Exception as e:   # noqa: BLE001 - libfranka's connection errors have several types
        print(f"parl.deploy: cannot connect to {a.host}: {type(e).__name__}: {one_line(e)}", file=sys.stderr)
        return 2
    try:
        check_robot(robot, rt)      # e.g. a policy trained with reference.integration=update
    except ValueError as e:
        print(f"parl.deploy: {one_line(e)}; nothing was commanded", file=sys.stderr)
        return 2
    if a.dry_run:
        checks = dry_run_checks(robot, rt)
        for ok, msg in checks:
            print(f"[{'ok' if ok else 'FAIL'}] {msg}")
        bad = sum(not ok for ok, _ in checks)
        print(f"parl.deploy: dry run {'passed' if not bad else f'failed ({bad} checks)'}; nothing was commanded")
        return 0 if not bad else 1
    return run_episodes(robot, rt, a.episodes, a.seconds, Path(a.out))


if __name__ == "__main__":
    sys.exit(main())
