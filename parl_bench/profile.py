"""`python -m parl_bench --profile`: where the time goes.

* breakdown of one 1 kHz tick, in contact: the loop built up layer by layer from the same
  snapshot (mj_step1+mj_step2, + controller.apply, + record_tick, full PegInHoleSim.advance),
  interleaved, and the pieces called alone (mj_jacSite, impedance_kernel, record_tick);
* cProfile of a tcp_vel TransformedEnv.step_and_maybe_reset loop, of sac_update (batch 256, 2x256), of the
  training Collector (tcp_vel, policy-driven) and of one evaluation episode (parl.rollout.grid.run_grid_episode,
  the evaluation's env.rollout bypass).
Reports go to <out>/profile_<timestamp>/ and the top entries are printed.
"""
from __future__ import annotations

import cProfile
import datetime as _dt
import io
import pstats
import sys
from pathlib import Path

import mujoco
import numpy as np
import torch

from parl_bench.timing import Clock, interleave, rate
from parl.sim.impedance import impedance_kernel
from parl.sim.native_loop import record_tick


def tick_breakdown(n: int, rounds: int) -> list[tuple[str, float, float]]:
    from parl_bench.physics import REF_EVERY, contact_state
    fs = contact_state()
    sim = fs.sim
    m, d, ctrl, tr, sensor = sim.m, sim.d, sim.controller, sim.traj, sim.sensor
    site, R_site = sim.scene.ids.peg_tip, d.site_xmat[sim.scene.ids.ft_site].reshape(3, 3)
    s1, s2 = mujoco.mj_step1, mujoco.mj_step2
    ca = sim.scene.ids.tool_contact_adr

    def layer(k):
        def run():
            fs.restore()
            i0 = tr.n
            with Clock() as c:
                if k == 4:
                    sim.advance(n, fs.hold, REF_EVERY)
                else:
                    for i in range(n):
                        s1(m, d)
                        if k >= 2:
                            ctrl.apply()
                        s2(m, d)
                        if k >= 3:
                            record_tick(i0 + i, 0.0, d.site_xpos[site], ctrl.twist, d.sensordata, sensor.fa,
                                        sensor.ta, ca, R_site, sensor.hold_world, sensor.com, ctrl.tau, ctrl.x_d,
                                        d.qacc, tr.t, tr.pos, tr.vel, tr.wrench, tr.tau, tr.x_d, tr.contact)
            return c.sample(steps=n)
        return run

    def alone(which):
        def run():
            fs.restore()
            mujoco.mj_step1(m, d)
            jp, jr = ctrl._jacp, ctrl._jacr
            g = ctrl.gains
            with Clock() as c:
                if which == "jacSite":
                    for _ in range(n):
                        mujoco.mj_jacSite(m, d, jp, jr, site)
                elif which == "impedance_kernel":
                    for _ in range(n):
                        impedance_kernel(jp, jr, d.qpos, d.qvel, d.site_xpos[site], d.site_xmat[site].reshape(3, 3),
                                         ctrl.x_d, ctrl.xdot_d, ctrl.R_d, ctrl.K, ctrl.D, g.rot_stiffness,
                                         g.rot_damping, g.null_stiffness, g.null_damping, ctrl.q_null, d.qfrc_bias,
                                         ctrl.tau_max, ctrl.tau, ctrl.twist)
                elif which == "record_tick":
                    i0 = tr.n
                    for i in range(n):
                        record_tick(i0 + i, 0.0, d.site_xpos[site], ctrl.twist, d.sensordata, sensor.fa, sensor.ta,
                                    ca, R_site, sensor.hold_world, sensor.com, ctrl.tau, ctrl.x_d, d.qacc, tr.t,
                                    tr.pos, tr.vel, tr.wrench, tr.tau, tr.x_d, tr.contact)
                elif which == "mjdata_attr_access":
                    for _ in range(n):
                        d.qpos, d.qvel, d.site_xpos[site], d.site_xmat[site].reshape(3, 3), d.qfrc_bias
            return c.sample(steps=n)
        return run

    cases = {"step1+step2": layer(1), "+ controller.apply": layer(2), "+ record_tick": layer(3),
             "advance (all)": layer(4)}
    for w in ("jacSite", "impedance_kernel", "record_tick", "mjdata_attr_access"):
        cases[f"alone: {w}"] = alone(w)
    res = interleave(cases, rounds)
    return [(k, 1e6 / rate(v, "steps"), 1e6 / rate(v, "steps", "cpu")) for k, v in res.items()]


def _profile(fn, path: Path, top: int) -> str:
    pr = cProfile.Profile()
    pr.enable()
    fn()
    pr.disable()
    pr.dump_stats(str(path.with_suffix(".prof")))
    buf = io.StringIO()
    st = pstats.Stats(pr, stream=buf).strip_dirs()
    st.sort_stats("tottime").print_stats(top)
    buf.write("\n--- by cumulative time ---\n")
    st.sort_stats("cumulative").print_stats(top)
    text = buf.getvalue()
    path.with_suffix(".txt").write_text(text)
    return text


def env_step_loop(n: int):
    """The env side of collection: step_and_maybe_reset on the carrier it returns."""
    from parl.envs.factory import make_env
    env = make_env(action="tcp_vel", seed=0)
    g = torch.Generator().manual_seed(0)
    acts = torch.rand(n, 3, generator=g) * 2 - 1
    state = {"td": env.reset()}

    def run():
        td = state["td"]
        for i in range(n):
            td.set("action", acts[i])
            _, td = env.step_and_maybe_reset(td)
    return run


def sac_loop(n: int):
    from parl_bench import sac as sac_bench
    from parl.agents.sac import sac_update
    loss, upd, opt = sac_bench.build()
    batches = sac_bench.random_batches(4)
    sac_update(loss, upd, opt, batches[0])

    def run():
        for i in range(n):
            sac_update(loss, upd, opt, batches[i % 4])
    return run


def collector_loop(n_batches: int):
    """The training Collector as train() builds it (make_collector, the learner's collection policy)."""
    from parl.agents.learner import build_learner
    from parl.config import compose, env_kwargs
    from parl.training.loop import make_collector, make_train_env
    cfg = compose(["~experiment", "action=tcp_vel"])   # no preset: conf/tuned/tcp_vel/base.yaml's learner values
    env = make_train_env(env_kwargs(cfg), 0)
    learner = build_learner(cfg.algo, env, "cpu")
    col = make_collector(env, learner.collection_policy, int(cfg.algo.frames_per_batch))
    col.reset()
    it = iter(col)
    next(it)

    def run():
        for _ in range(n_batches):
            next(it)
        col.shutdown()
    return run


def eval_episode():
    from parl.agents.sac import make_actor_critic
    from parl.envs.factory import make_env
    from parl.rollout.grid import run_grid_episode
    env = make_env(action="tcp_vel", seed=0)
    actor, _ = make_actor_critic(env, (256, 256))
    return lambda: run_grid_episode(env, actor, 12345, np.zeros(2))


def run(out: Path, quick: bool = False, top: int = 25) -> None:
    torch.set_num_threads(1)
    d = Path(out) / f"profile_{_dt.datetime.now().strftime('%Y%m%d-%H%M%S')}"
    d.mkdir(parents=True, exist_ok=True)
    n, rounds = (300, 3) if quick else (1000, 15)
    rows = tick_breakdown(n, rounds)
    lines = ["1 kHz tick breakdown, peg pressed on the block (us per physics step; wall | cpu)"]
    lines += [f"  {k:<28} {w:8.2f} | {c:8.2f}" for k, w, c in rows]
    text = "\n".join(lines)
    (d / "tick_breakdown.txt").write_text(text + "\n")
    print(text)
    jobs = [("env_step_tcp_vel", env_step_loop(300 if quick else 3000)),
            ("sac_update", sac_loop(10 if quick else 100)),
            ("collector_tcp_vel", collector_loop(10 if quick else 100)),
            ("eval_episode_tcp_vel", eval_episode())]
    for name, fn in jobs:
        print(f"\n===== cProfile: {name} =====", flush=True)
        t = _profile(fn, d / name, top)
        print(t.split("--- by cumulative time ---")[0])
    print(f"bench: profiles in {d}", file=sys.stderr)
