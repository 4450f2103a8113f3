"""Sections 1-2: raw MuJoCo stepping against the 1 kHz controlled loop, peg in contact and free.

Contact state: the hole is moved 40 mm away so a solid block top lies under the peg; the
impedance controller presses the tip 5 mm into it for 3 s, which leaves the peg resting on the
top, pushed down with K * 5 mm. Free state: the start pose, 30 mm above the block, held for
0.5 s. The full MuJoCo integration state (warm start, ctrl and mocap included) and the task
counters are snapshotted there, and every timed block starts from that snapshot, so the raw
and the controlled blocks step the very same state. Raw blocks keep the last controller torque
frozen in `ctrl`.
"""
from __future__ import annotations

import mujoco
import numpy as np

from parl_bench.timing import Clock, Sample, interleave, rate, ratio, spread
from parl.tasks.peg_in_hole.rules import TaskConfig
from parl.tasks.peg_in_hole.task import PegInHoleSim

REF_EVERY = 10          # hold reference queried at 100 Hz (the APF reference rate); torque at 1 kHz
PRESS_DEPTH = 0.005     # m the contact target lies below the block top (K * depth = 5 N)
LEAD = 0.010            # m, bounded lead while settling onto the block


class FrozenState:
    """A sim plus a snapshot of it; `restore()` puts both MuJoCo and the task counters back."""

    def __init__(self, sim: PegInHoleSim, hold_target: np.ndarray):
        self.sim = sim
        m, d = sim.m, sim.d
        self.spec = mujoco.mjtState.mjSTATE_INTEGRATION
        self.state = np.empty(mujoco.mj_stateSize(m, self.spec))
        mujoco.mj_getState(m, d, self.state, self.spec)
        self.tick, self.n = sim.tick, sim.traj.n
        self.p, self.v = sim.tip_pos.copy(), sim.tip_vel.copy()
        self.hold_target = np.asarray(hold_target, dtype=float).copy()
        zero = np.zeros(3)
        self.hold = lambda p, v: (self.hold_target, zero)

    def restore(self) -> None:
        s = self.sim
        mujoco.mj_setState(s.m, s.d, self.state, self.spec)
        s.tick, s.traj.n = self.tick, self.n
        s.inserted_ticks = s.sat_ticks = 0
        s._p[:] = self.p
        s._v[:] = self.v

    def ncon(self) -> int:
        return int(self.sim.d.ncon)


def contact_state() -> FrozenState:
    sim = PegInHoleSim(TaskConfig(frozen_noise=True))
    sim.reset(hole_offset=np.array([0.04, 0.0]), estimate_error=np.zeros(2))   # solid block under the peg
    p0 = sim.tip_pos.copy()
    target = np.array([p0[0], p0[1], sim.hole_top[2] - PRESS_DEPTH])
    zero = np.zeros(3)

    def toward(p, v):
        d = target - p
        n = float(np.linalg.norm(d))
        return (target if n <= LEAD else p + d * (LEAD / n)), zero

    r = sim.advance(3000, toward, REF_EVERY)
    if r.steps != 3000 or r.sim_error:
        raise RuntimeError(f"bench: settling onto the block failed ({r})")
    mujoco.mj_forward(sim.m, sim.d)
    if sim.d.ncon == 0:
        raise RuntimeError("bench: the peg is not in contact after settling on the block")
    return FrozenState(sim, target)


def free_state() -> FrozenState:
    sim = PegInHoleSim(TaskConfig(frozen_noise=True))
    sim.reset(hole_offset=np.zeros(2), estimate_error=np.zeros(2))
    target = sim.tip_pos.copy()
    zero = np.zeros(3)
    r = sim.advance(500, lambda p, v: (target, zero), REF_EVERY)
    if r.steps != 500 or r.sim_error:
        raise RuntimeError(f"bench: holding the start pose failed ({r})")
    return FrozenState(sim, target)


def _cases(fs: FrozenState, n: int, ncon_log: dict[str, list[int]]):
    m, d = fs.sim.m, fs.sim.d
    step, step1, step2 = mujoco.mj_step, mujoco.mj_step1, mujoco.mj_step2

    def raw() -> Sample:
        fs.restore()
        with Clock() as c:
            for _ in range(n):
                step(m, d)
        ncon_log["raw"].append(fs.ncon())
        return c.sample(steps=n)

    def split() -> Sample:
        fs.restore()
        with Clock() as c:
            for _ in range(n):
                step1(m, d)
                step2(m, d)
        ncon_log["split"].append(fs.ncon())
        return c.sample(steps=n)

    def controlled() -> Sample:
        fs.restore()
        with Clock() as c:
            res = fs.sim.advance(n, fs.hold, REF_EVERY)
        if res.steps != n:
            raise RuntimeError(f"bench: controlled block stopped early ({res})")
        ncon_log["controlled"].append(fs.ncon())
        return c.sample(steps=n)

    return {"raw": raw, "split": split, "controlled": controlled}


def run(quick: bool) -> tuple[dict, dict]:
    """Returns (figures, context)."""
    n = 500 if quick else 1000
    rounds = 4 if quick else 25
    figs, ctx = {}, {"block_steps": n, "rounds": rounds, "ref_every": REF_EVERY, "press_depth_m": PRESS_DEPTH}
    for name, make in (("contact", contact_state), ("free", free_state)):
        fs = make()
        ncon = {"raw": [], "split": [], "controlled": []}
        res = interleave(_cases(fs, n, ncon), rounds)
        for case in ("raw", "split", "controlled"):
            figs[f"physics.{name}.{case}_steps_per_s"] = rate(res[case], "steps")
            figs[f"physics.{name}.{case}_steps_per_cpu_s"] = rate(res[case], "steps", "cpu")
        figs[f"physics.{name}.controlled_over_raw"] = ratio(res["controlled"], res["raw"], "steps")
        figs[f"physics.{name}.controlled_over_raw_cpu"] = ratio(res["controlled"], res["raw"], "steps", "cpu")
        figs[f"physics.{name}.split_over_raw"] = ratio(res["split"], res["raw"], "steps")
        # Controller + task bookkeeping per step on top of raw stepping, from the paired blocks.
        per = [(c.wall / n - r.wall / n) * 1e6 for c, r in zip(res["controlled"], res["raw"])]
        ctx[f"{name}_controller_overhead_us_per_step_median"] = float(np.median(per))
        ctx[f"{name}_controlled_over_raw_iqr"] = spread(res["controlled"], res["raw"], "steps")
        ctx[f"{name}_ncon_at_block_end"] = {k: [min(v), max(v)] for k, v in ncon.items()}
    return figs, ctx
