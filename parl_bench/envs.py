"""Section 3: decision steps per second of each interface, from the bare simulation up to the
TorchRL env the collector steps, on identical trajectories.

Four paths, each with its own env instance, all fed the same random actions and the same hole
offsets / estimation errors at every reset, so the physics they run is the same state by state:
  bare      interface.begin_decision + sim.advance (+ the env's reset logic without observations)
  env_step  ImpedanceEnv._step: bare + reward, observation buffer, output TensorDict (parl code)
  base      ImpedanceEnv step + step_mdp + reset on done: + TorchRL EnvBase (done handling,
            "next" nesting, step_mdp carrier, reset on done)
  torchrl   the same on the TransformedEnv: + InterfaceTransform (action map, flat
            observation): the env side of what the Collector runs per frame
The TorchRL paths are driven like the collector drives them, by the body of
EnvBase.step_and_maybe_reset (step, _step_mdp, reset where done) written out so that the reset
gets the episode's offsets (`reset(..., hole_offset=, estimate_error=)`): the carrier gets the
next action and is passed back in. The blocks of the four paths
are interleaved round by round.
"""
from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDict

from parl_bench.timing import Clock, Sample, interleave, rate, ratio, spread
from parl.envs.factory import interface_transform, make_env

INTERFACES = ("apf", "tcp_vel", "tcp_pose", "vices")
PATHS = ("bare", "env_step", "base", "torchrl")


class Path:
    """One env instance stepped along one path; keeps its position in the shared streams."""

    def __init__(self, kind: str, action: str, actions_norm: torch.Tensor, actions_phys: torch.Tensor,
                 offsets: np.ndarray, errors: np.ndarray):
        self.kind = kind
        self.env = make_env(action=action, seed=0)
        self.base = self.env.base_env
        self.sim, self.iface = self.base.sim, self.base.interface
        self.a_norm, self.a_phys = actions_norm, actions_phys
        self.a_phys64 = actions_phys.numpy().astype(np.float64)
        self.offsets, self.errors = offsets, errors
        self.i = 0          # next action
        self.episode = 0    # next reset's offset
        self.episodes_done = 0
        self.td = None
        self._reset()

    def _reset(self) -> None:
        episode = self._next_episode()
        self.episode += 1
        b = self.base
        if self.kind == "bare":
            s, it = self.sim, self.iface
            s.reset(episode["hole_offset"], episode["estimate_error"])
            it.reset(b.law)
            x0 = b.reference.reset(s.tip_pos, s.tip_pos)
            s.controller.set_target(x0, np.zeros(3))
            return
        if self.kind == "torchrl":
            self.td = self.env.reset(**episode)
        elif self.kind == "base":
            self.td = b.reset(**episode)
        else:
            b.reset(**episode)
            self.td = TensorDict({"action": self.a_phys[0]}, [])

    def _next_episode(self) -> dict:
        """The reset arguments of the next episode (its hole offset and estimation error)."""
        k = self.episode % len(self.offsets)
        return {"hole_offset": self.offsets[k], "estimate_error": self.errors[k]}

    def block(self, n: int) -> Sample:
        sim, iface = self.sim, self.iface
        steps = 0
        with Clock() as c:
            if self.kind == "bare":
                ref_fn, ds, re = self.base._ref_fn, iface.decision_steps, iface.ref_every
                integ = self.base._integrator     # the env's target integration rule (tick: its reference)
                low, high, law = iface.low, iface.high, self.base.law
                for _ in range(n):
                    a = np.clip(self.a_phys64[self.i % len(self.a_phys64)], low, high)
                    self.i += 1
                    iface.begin_decision(a, law)
                    res = sim.advance(ds, ref_fn, re, integ)
                    steps += res.steps
                    if res.success or res.timeout or res.sim_error:
                        self.episodes_done += 1
                        self._reset()
            elif self.kind == "env_step":
                td, step = self.td, self.base._step
                for _ in range(n):
                    td.set("action", self.a_phys[self.i % len(self.a_phys)])
                    self.i += 1
                    t0 = sim.tick
                    out = step(td)
                    steps += sim.tick - t0
                    if out.get("done").item():
                        self.episodes_done += 1
                        self._reset()
                        td = self.td
            else:
                env = self.env if self.kind == "torchrl" else self.base
                acts = self.a_norm if self.kind == "torchrl" else self.a_phys
                td = self.td
                for _ in range(n):
                    td.set("action", acts[self.i % len(acts)])
                    self.i += 1
                    t0 = sim.tick
                    out = env.step(td)
                    td = env._step_mdp(out)
                    nxt = out.get("next")
                    if nxt.get("done").item():
                        td = env.reset(td, select_reset_only=True, **self._next_episode())
                        steps += int(nxt.get("physics_steps").item())
                        self.episodes_done += 1
                        self.episode += 1
                    else:
                        steps += sim.tick - t0
                self.td = td
        return c.sample(decisions=n, steps=steps)


def run(quick: bool, interfaces=INTERFACES) -> tuple[dict, dict]:
    rounds = 3 if quick else 15
    figs, ctx = {}, {"rounds": rounds}
    for name in interfaces:
        probe = make_env(action=name, seed=0)
        iface = probe.base_env.interface
        n = (1 if quick else 2) if iface.decision_steps >= 500 else (30 if quick else 150)
        g = torch.Generator().manual_seed(0)
        n_act = (rounds + 2) * n + 1
        a_norm = torch.rand(n_act, iface.action_dim, generator=g) * 2 - 1
        with torch.no_grad():
            a_phys = interface_transform(probe)._inv_apply_transform(a_norm)
        rng = np.random.default_rng(0)
        offsets = rng.uniform(-0.05, 0.05, size=(64, 2))
        errors = rng.normal(0.0, 0.0015, size=(64, 2))
        paths = {k: Path(k, name, a_norm, a_phys, offsets, errors) for k in PATHS}
        res = interleave({k: (lambda p=p: p.block(n)) for k, p in paths.items()}, rounds)
        steps = {k: sum(s.units["steps"] for s in v) for k, v in res.items()}
        if len(set(steps.values())) != 1:
            # Same actions and resets on every path: the physics must have run in lockstep.
            raise RuntimeError(f"bench: env paths diverged for {name}: physics steps {steps}")
        for k in PATHS:
            figs[f"env.{name}.{k}_decisions_per_s"] = rate(res[k], "decisions")
            figs[f"env.{name}.{k}_physics_steps_per_s"] = rate(res[k], "steps")
        figs[f"env.{name}.torchrl_over_bare"] = ratio(res["torchrl"], res["bare"], "decisions")
        figs[f"env.{name}.torchrl_over_bare_cpu"] = ratio(res["torchrl"], res["bare"], "decisions", "cpu")
        figs[f"env.{name}.env_step_over_bare"] = ratio(res["env_step"], res["bare"], "decisions")
        figs[f"env.{name}.base_over_bare"] = ratio(res["base"], res["bare"], "decisions")
        # Paired per-decision overheads (us) of each layer over the one below it.
        def over(a, b):
            return float(np.median([(x.wall - y.wall) / n * 1e6 for x, y in zip(res[a], res[b])]))
        ctx[name] = {"decision_steps": iface.decision_steps, "ref_every": iface.ref_every, "block_decisions": n,
                     "physics_steps_per_path": steps["bare"],
                     "episodes_per_path": paths["bare"].episodes_done,
                     "torchrl_over_bare_iqr": spread(res["torchrl"], res["bare"], "decisions"),
                     "overhead_us_per_decision": {"env_step_minus_bare": over("env_step", "bare"),
                                                  "base_minus_env_step": over("base", "env_step"),
                                                  "torchrl_minus_base": over("torchrl", "base"),
                                                  "torchrl_minus_bare": over("torchrl", "bare")}}
    return figs, ctx
