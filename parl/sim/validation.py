"""`python -m parl.sim.validation`: the physical checks of the simulated world, as measured
figures (the tests in tests/test_physics.py assert the same scenarios against their limits).

Prints, noise off: start-pose drift, free-space 10 mm step (settling error, overshoot), tared
free-hold force, pressing force vs K * 5 mm, centred insertion (time, deepest penetration),
3 mm off-centre rim contact (wrench signal), and the speed of controller + physics against raw
mj_step in contact, measured in one run.
"""
from __future__ import annotations

import time

import mujoco
import numpy as np

from parl.sim.task import PegInHoleSim, TaskConfig

LEAD = 0.010


def toward(target, lead=LEAD):
    target = np.asarray(target, dtype=float)
    zero = np.zeros(3)

    def ref(p, v):
        d = target - p
        n = float(np.linalg.norm(d))
        return (target if n <= lead else p + d * (lead / n)), zero
    return ref


def measure() -> dict:
    sim = PegInHoleSim(TaskConfig(frozen_noise=True, timeout=30.0))
    out = {}
    sim.reset()
    p0 = sim.tip_pos.copy()
    sim.advance(2000, toward(p0), 10)
    tr = sim.episode_trajectory()
    out["hold_drift_mm"] = 1e3 * float(np.abs(tr["pos"] - p0).max())
    out["free_hold_force_N"] = float(np.linalg.norm(tr["wrench_true"][:, :3], axis=1).max())
    sim.reset()
    tgt = p0 + np.array([0.010, 0.0, 0.0])
    sim.advance(2000, toward(tgt, lead=1.0), 10)
    x = sim.episode_trajectory()["pos"][:, 0] - p0[0]
    out["step_final_error_mm"] = 1e3 * abs(0.010 - x[1499])
    out["step_overshoot_pct"] = 100 * max(0.0, x.max() - 0.010) / 0.010
    sim.reset(hole_offset=np.array([0.04, 0.0]))
    top = sim.hole_top[2]
    sim.advance(3000, toward([p0[0], p0[1], top - 0.005], lead=1.0), 10)
    w = sim.episode_trajectory()["wrench_true"][-500:]
    out["press_force_N"] = float(w[:, 2].mean())
    out["press_expected_N"] = float(sim.controller.K[2] * (sim.tip_pos[2] - (top - 0.005)))
    sim.reset()
    pen = 0.0
    n = 0
    while not sim.success and n < 8000:
        sim.advance(1, toward(sim.goal), 10)
        d = sim.d
        if d.ncon:
            pen = min(pen, min(d.contact[i].dist for i in range(d.ncon)))
        n += 1
    out["insert_success"] = bool(sim.success)
    out["insert_success_time_s"] = sim.success_time
    out["insert_max_penetration_mm"] = -1e3 * pen
    sim.reset(hole_offset=np.array([0.0, 0.003]))
    sim.advance(3000, toward([p0[0], p0[1], sim.goal[2]]), 10)
    w = sim.episode_trajectory()["wrench_true"][-500:]
    out["rim_normal_force_N"] = float(w[:, 2].mean())
    out["rim_lateral_force_N"] = float(np.linalg.norm(w[:, :2], axis=1).mean())
    out["rim_torque_Nm"] = float(np.linalg.norm(w[:, 3:], axis=1).mean())
    out["rim_inserted"] = bool(sim.success or sim.tip_pos[2] < sim.hole_top[2] - 0.001)
    # Speed in contact, one run: controller + physics vs raw mj_step from the same state.
    sim.reset(hole_offset=np.array([0.04, 0.0]))
    hold = toward([p0[0], p0[1], top - 0.005], lead=1.0)
    sim.advance(500, hold, 10)
    state = np.empty(mujoco.mj_stateSize(sim.m, mujoco.mjtState.mjSTATE_FULLPHYSICS))
    mujoco.mj_getState(sim.m, sim.d, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    ctrl_rates, raw_rates = [], []
    for _ in range(3):
        sim.max_ticks = sim.tick + 100000
        t = time.perf_counter()
        sim.advance(3000, hold, 10)
        ctrl_rates.append(3000 / (time.perf_counter() - t))
        mujoco.mj_setState(sim.m, sim.d, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        t = time.perf_counter()
        for _ in range(3000):
            mujoco.mj_step(sim.m, sim.d)
        raw_rates.append(3000 / (time.perf_counter() - t))
        mujoco.mj_setState(sim.m, sim.d, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    out["contacts_during_speed_test"] = int(sim.d.ncon)
    out["controller_physics_steps_per_s"] = float(np.median(ctrl_rates))
    out["raw_mj_step_per_s"] = float(np.median(raw_rates))
    out["speed_ratio"] = out["controller_physics_steps_per_s"] / out["raw_mj_step_per_s"]
    return out


if __name__ == "__main__":
    for k, v in measure().items():
        print(f"{k:34s} {v:.4g}" if isinstance(v, float) else f"{k:34s} {v}")
