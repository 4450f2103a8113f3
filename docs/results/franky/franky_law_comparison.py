"""Which impedance law should FrankyRobot run? One commanded trajectory, three robots.

    PYTHONPATH=$PWD .venv/bin/python docs/results/franky/franky_law_comparison.py [--out docs/results/franky/law_comparison.json]

The same 100 Hz equilibrium trajectory (relative to each robot's start tip: 0.5 s hold, 20 mm
along +x at 20 mm/s, 20 mm down at 20 mm/s, 0.5 s hold; free space, no contact), nominal gains
K = 1000 N/m, D = 2 sqrt(K 3 kg) (parl's defaults), sent to
  * SimRobot (parl's Panda, parl's law at 1 kHz in the simulator: what training saw),
  * FrankyRobot law="franky" on franky-sim (franky's C++ Cartesian impedance tracking),
  * FrankyRobot law="parl" on franky-sim (parl's kernel in a Python thread -> SimpleTorqueMotion).
Reported per robot: RMS / max of |tip - x_d| (tracking error, x_d of the period the state ends)
and, against SimRobot, RMS / max of the difference of the tip displacements from the start; for
the franky cell also the state rate (robot ms per wall s) and the command wait.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

PERIOD = 0.01


def trajectory() -> tuple[np.ndarray, np.ndarray]:
    """(offsets (N, 3), velocities (N, 3)) of the commanded equilibrium from the start tip."""
    v = 0.02
    segs = [(50, np.zeros(3)), (100, np.array([v, 0, 0])), (100, np.array([0, 0, -v])), (50, np.zeros(3))]
    off, vel, x = [], [], np.zeros(3)
    for n, u in segs:
        for _ in range(n):
            x = x + u * PERIOD
            off.append(x.copy())
            vel.append(u.copy())
    return np.array(off), np.array(vel)


def drive(robot, start, off, vel) -> np.ndarray:
    tips = []
    for o, u in zip(off, vel):
        robot.command(start + o, u)
        tips.append(robot.read_state().tip_pos)
    return np.array(tips)


def metrics(tips, start, off, ref_disp=None) -> dict:
    err = np.linalg.norm(tips - (start + off), axis=1)
    out = {"tracking_rms_mm": 1e3 * float(np.sqrt(np.mean(err ** 2))), "tracking_max_mm": 1e3 * float(err.max())}
    if ref_disp is not None:
        d = np.linalg.norm((tips - start) - ref_disp, axis=1)
        out.update(vs_simrobot_rms_mm=1e3 * float(np.sqrt(np.mean(d ** 2))), vs_simrobot_max_mm=1e3 * float(d.max()))
    return out


def main(argv=None) -> int:
    import torch
    torch.set_num_threads(1)
    from parl.deploy.franky_cell import FrankySimCell
    from parl.deploy.sim_robot import SimRobot
    from parl.sim.impedance import ImpedanceGains

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="docs/results/franky/law_comparison.json")
    a = ap.parse_args(argv)
    off, vel = trajectory()
    g = ImpedanceGains()
    K, D = np.asarray(g.stiffness, float), g.damping()

    sim = SimRobot(seed=0)
    sim.reset(hole_offset=(0.0, 0.0), estimate_error=(0.0, 0.0))
    s0 = sim.read_state().tip_pos
    tips = []
    for o, u in zip(off, vel):
        sim.command(s0 + o, u)
        tips.append(sim.read_state().tip_pos)
    tips = np.array(tips)
    ref_disp = tips - s0
    results = {"SimRobot (parl Panda, parl law 1 kHz)": metrics(tips, s0, off)}

    with FrankySimCell() as cell:
        for law in ("franky", "parl"):
            # state_timeout 0.5 s: the in-process server shares the GIL with a Python law thread
            robot = cell.connect((K, D), law=law, state_timeout=0.5)
            robot.start()
            t_start = robot.read_state().time
            try:
                for _ in range(50):                       # settle at the start pose
                    robot.command(robot._x_e, np.zeros(3))
                start = robot.read_state().tip_pos
                w0, t0 = time.perf_counter(), robot.read_state().time
                tips = drive(robot, start, off, vel)
                wall, robot_s = time.perf_counter() - w0, robot.read_state().time - t0
                m = metrics(tips, start, off, ref_disp)
                m.update(robot_time_per_wall_s=robot_s / wall,
                         command_wait_ms_mean=float(np.mean(robot.stats["command_wait_ms"])))
            except Exception as e:   # noqa: BLE001 - recorded: a law that cannot run here is a result
                m = {"failed": f"{type(e).__name__}: {e}"}
            if law == "parl":
                m["law_updates_per_robot_ms"] = robot._law_ticks / max(1.0, 1e3 * (robot.read_state().time - t_start))
                if robot._law_error:
                    m["law_error"] = robot._law_error
            robot.hold()
            name = {"franky": "FrankyRobot law=franky (franky C++ tracking, franky-sim FR3)",
                    "parl": "FrankyRobot law=parl (parl kernel in Python -> torque motion, franky-sim FR3)"}[law]
            results[name] = m
            time.sleep(0.3)
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"trajectory": "0.5 s hold, +20 mm x at 20 mm/s, -20 mm z at 20 mm/s, 0.5 s hold",
                               "gains": {"K": K.tolist(), "D": D.tolist()}, "results": results}, indent=2) + "\n")
    for k, v in results.items():
        print(k, json.dumps({n: (round(x, 3) if isinstance(x, float) else x) for n, x in v.items()}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
