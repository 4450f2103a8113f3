"""The 1 kHz loop between two reference updates as one compiled call.

Per tick: mj_step1 -> mj_jacSite -> impedance law -> ctrl -> mj_step2 -> record the tick ->
fault / task-end / timeout bookkeeping. Whether the episode has ended is the task's rule: a
compiled kernel of signature TASK_KERNEL (a numba `cfunc`, parl.tasks.base.Task.kernel) that the
loop calls at every tick with this tick's tip position, twist and tared wrench, the task's float
parameters and its integer state (updated in place). Passed as a C function pointer type, one
compiled loop serves every task and stays in numba's on-disk cache (a dispatcher argument would
make the loop recompile in every process).
MuJoCo's C functions are called from numba by symbol (`numba.types.ExternalFunction`) after
libmujoco -- the library the mujoco wheel ships -- is loaded into the process with llvmlite, so
nothing is built at install time and numba can still cache the compiled loop on disk (a symbol, unlike a ctypes address, is the same in every
process). Called from Python once per reference period (10 ticks for PA-RL at 100 Hz, one
decision for the baselines) instead of five Python->C transitions per tick: the per-tick Python
overhead was ~22 us on ~44 us of MuJoCo work in contact (measured with the bench,
parl_bench/).

The arithmetic is that of CartesianImpedance.apply (the same kernel) in the same order as the
Python loop it replaced (tests/test_native_loop.py checks trajectories bit for bit against it).

Target integration at the control rate (`integrate`, reading R11): every tick, after mj_step1,
the bounded reference advances by one physics step from the latest desired velocity `v_cmd`
(parl.control.reference._bounded_step with dt = 1 ms: sat v_max, lead l_max around this tick's
tip, workspace X, each where it applies) and the impedance target (x_d, xdot_d) follows; without
it the target stays where the last reference update put it (one jump per update).
"""
from __future__ import annotations

import glob
import os

import llvmlite.binding as llvm
import mujoco
import numba
import numpy as np
from numba import types

from parl.control.reference import _bounded_step
from parl.sim.ft_sensor import tare_wrench
from parl.sim.impedance import impedance_kernel


def _load_libmujoco() -> str:
    found = sorted(glob.glob(os.path.join(os.path.dirname(mujoco.__file__), "libmujoco.so*")))
    if not found:
        raise ImportError(f"parl.sim.native_loop: no libmujoco.so* next to {mujoco.__file__}; "
                          "the mujoco wheel is expected to ship it")
    llvm.load_library_permanently(found[0])
    return found[0]


LIBMUJOCO = _load_libmujoco()
_step_sig = types.void(types.voidptr, types.voidptr)
mj_step1 = types.ExternalFunction("mj_step1", _step_sig)
mj_step2 = types.ExternalFunction("mj_step2", _step_sig)
mj_jacSite = types.ExternalFunction(
    "mj_jacSite", types.void(types.voidptr, types.voidptr, types.voidptr, types.voidptr, types.int32))

# state[] slots (int64), shared with parl.sim.world.ImpedanceSim.advance
TICK, SAT, TRAJ_N = 0, 1, 2
# return codes
RAN, SUCCESS, TIMEOUT, NONFINITE, SATURATED, TASK_END = 0, 1, 2, 3, 4, 5

# The task's per-tick rule: (tip position (3,), tip twist (6,), tared wrench (6,), task params,
# task state) -> KERNEL_RUN (go on), KERNEL_SUCCESS (the episode succeeded on this tick) or
# KERNEL_END (it ended without success, e.g. a task's force limit). Arrays are C-contiguous.
TASK_KERNEL = types.int64(types.float64[::1], types.float64[::1], types.float64[::1], types.float64[::1],
                          types.int64[::1])
KERNEL_RUN, KERNEL_SUCCESS, KERNEL_END = 0, 1, 2


@numba.njit(cache=True)
def record_tick(i, t, p, twist, sd, fa, ta, ca, R_site, hold_world, com, tau, x_d, qacc,
                T_t, T_pos, T_vel, T_wr, T_tau, T_xd, T_cf):
    """Writes tick i of the trajectory; returns False if the state is non-finite. ca: sensordata
    address of the tool's net contact force (3,), whose norm goes to T_cf[i]."""
    T_t[i] = t
    for k in range(3):
        T_pos[i, k] = p[k]
        T_vel[i, k] = twist[k]
        T_xd[i, k] = x_d[k]
    for k in range(tau.shape[0]):
        T_tau[i, k] = tau[k]
    tare_wrench(sd, fa, ta, R_site, hold_world, com, T_wr[i])
    T_cf[i] = np.sqrt(sd[ca] * sd[ca] + sd[ca + 1] * sd[ca + 1] + sd[ca + 2] * sd[ca + 2])
    for k in range(qacc.shape[0]):
        if not np.isfinite(qacc[k]):
            return False
    return True


@numba.njit(cache=True)
def run_ticks(m_ptr, d_ptr, jacp_ptr, jacr_ptr, site, n, step1_done, state, max_ticks, sat_limit, dt,
              jacp, jacr, qpos, qvel, p, R, x_d, xdot_d, R_d, K, D, gains, q_null, bias, tau_max, tau, twist,
              ctrl, sd, fa, ta, ca, R_site, hold_world, com, qacc,
              T_t, T_pos, T_vel, T_wr, T_tau, T_xd, T_cf, kernel, task_params, task_state,
              integrate, ref_x, v_cmd, v_max, l_max, ws_low, ws_high, ref_dt, ref_xnew, ref_xdot, ref_xeff):
    """Up to n ticks; returns (ticks run, code). `step1_done`: the first tick's mj_step1 already
    ran (the caller queried the reference from its kinematics). gains = (kr, dr, kn, dn).
    integrate: advance the reference (state ref_x, ref_xdot, ref_xeff; scratch ref_xnew) by ref_dt
    from v_cmd at every tick and track it (the module docstring); v_cmd must be finite."""
    nj = tau.shape[0]
    for k in range(n):
        if state[TICK] >= max_ticks:
            return k, TIMEOUT
        if k > 0 or not step1_done:
            mj_step1(m_ptr, d_ptr)
        mj_jacSite(m_ptr, d_ptr, jacp_ptr, jacr_ptr, site)
        if integrate:
            if _bounded_step(ref_x, v_cmd, p, v_max, l_max, ws_low, ws_high, ref_dt, ref_xnew, ref_xdot, ref_xeff):
                return k, NONFINITE
            for i in range(3):
                ref_x[i] = ref_xnew[i]
                x_d[i] = ref_xnew[i]
                xdot_d[i] = ref_xdot[i]
        saturated = impedance_kernel(jacp, jacr, qpos, qvel, p, R, x_d, xdot_d, R_d, K, D, gains[0], gains[1],
                                     gains[2], gains[3], q_null, bias, tau_max, tau, twist)
        for j in range(nj):
            ctrl[j] = tau[j]
        mj_step2(m_ptr, d_ptr)
        # Record the state this tick's torque was computed from (time t = tick * dt).
        i = state[TRAJ_N]
        finite = record_tick(i, state[TICK] * dt, p, twist, sd, fa, ta, ca, R_site, hold_world, com, tau, x_d,
                             qacc, T_t, T_pos, T_vel, T_wr, T_tau, T_xd, T_cf)
        state[TRAJ_N] = i + 1
        state[TICK] += 1
        # Faults: a diverging simulation ends the episode instead of poisoning the data.
        if not finite:
            return k + 1, NONFINITE
        if saturated:
            state[SAT] += 1
            if state[SAT] >= sat_limit:
                return k + 1, SATURATED
        else:
            state[SAT] = 0
        # The task's rule, at the state this tick was recorded at.
        verdict = kernel(p, twist, T_wr[i], task_params, task_state)
        if verdict == KERNEL_SUCCESS:
            return k + 1, SUCCESS
        if verdict == KERNEL_END:
            return k + 1, TASK_END
    return n, RAN
