"""Export a trained policy as a self-contained artifact for the robot side.

    python -m parl.export <run dir> [--checkpoint best|last] [--out DIR]

writes DIR (default: <run dir>/export_<checkpoint>/):

  policy.pt    TorchScript module: `observation` (..., D) float32 -> the actor's deterministic
               normalized action (..., A) in [-1, 1]. policy.json is embedded too (extra file
               "policy.json"), so the archive alone is enough.
  policy.json  what the runtime needs besides the network: interface name and kwargs, physical
               action bounds and the decoding, decision and reference periods, the observation
               layout (keys in order, dims, offsets, scales), the reference bounds (v_max, l_max,
               which of them apply to the interface, workspace box relative to the nominal hole
               top), the target integration rule (tick | update), the controller gains, the source
               run and checkpoint, and the torch/TorchRL/parl versions.

Why TorchScript: it needs no dependency beyond torch (onnx is not installed here), the archive
loads with `torch.jit.load` in Python and with `torch::jit::load` from C++ libtorch on a robot
PC, and the module is a plain MLP whose scripted graph is exactly the training arithmetic.
torch 2.13 marks torch.jit deprecated (DeprecationWarning, silenced here and in the runtime) in
favour of torch.export, whose .pt2 programs need AOTInductor compilation to run from C++; the
TorchScript path still works in this torch and in libtorch.

The deterministic action reproduces TorchRL 0.14.1 exactly: under ExplorationType.DETERMINISTIC
the ProbabilisticActor returns `TanhNormal.deterministic_sample`, i.e. the base Normal's mean
(= `loc`, the first half of the MLP output as split by NormalParamExtractor's `chunk(2, -1)`)
pushed through the distribution's transforms: `SafeTanhTransform` (tanh clamped to
+-(1 - finfo(float32).resolution) = +-(1 - 1e-6)), then the affine map onto [low, high] only
when the bounds are not [-1, 1]. parl's actor is built on [-1, 1] (the interface transform maps
to physical units), so no affine map is applied; `tanh_loc` is False (parl.agents.sac). The export
checks the scripted module against the loaded actor on random observations and refuses to write
an artifact that differs by more than 1e-6.
"""
from __future__ import annotations

import argparse
import copy
import dataclasses
import json
import sys
from pathlib import Path

import warnings

import numpy as np
import torch
from torch import nn

from parl.deploy.runtime import POLICY_FILE, SPEC_FILE, SPEC_FORMAT
from parl.provenance import versions
from parl.tasks.peg_in_hole import STATE_OBSERVATIONS, state_observation_scales

CHECKPOINTS = {"best": "best.pt", "last": "checkpoint.pt"}
_EXPORT_ATOL = 1e-6


class DeterministicPolicy(nn.Module):
    """observation -> deterministic normalized action of a TanhNormal actor (see module doc)."""

    def __init__(self, layers: nn.Sequential, action_dim: int, low: torch.Tensor, high: torch.Tensor,
                 safe_tanh: bool = True):
        super().__init__()
        self.layers = layers
        self.action_dim = int(action_dim)
        low = torch.as_tensor(low, dtype=torch.float32).expand(self.action_dim).clone()
        high = torch.as_tensor(high, dtype=torch.float32).expand(self.action_dim).clone()
        self.affine = bool((low != -1.0).any() or (high != 1.0).any())
        self.register_buffer("center", (high + low) / 2)
        self.register_buffer("half_range", (high - low) / 2)
        self.safe_tanh = bool(safe_tanh)
        self.lim = 1.0 - float(torch.finfo(torch.float32).resolution)

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        loc = self.layers(observation)[..., : self.action_dim]
        a = torch.tanh(loc)
        if self.safe_tanh:
            a = a.clamp(-self.lim, self.lim)
        if self.affine:
            a = self.center + self.half_range * a
        return a


# -- loading a run ------------------------------------------------------------------------------
def load_run(run_dir, checkpoint: str = "best"):
    """(config as DictConfig, actor state dict, source metadata) of a run's checkpoint."""
    from omegaconf import OmegaConf

    run_dir = Path(run_dir)
    if checkpoint not in CHECKPOINTS:
        raise ValueError(f"checkpoint={checkpoint!r}: allowed: {sorted(CHECKPOINTS)}")
    path = run_dir / CHECKPOINTS[checkpoint]
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such checkpoint (is {run_dir} a parl run dir?)")
    ck = torch.load(path, map_location="cpu", weights_only=False)
    if "config" in ck:
        cfg = OmegaConf.create(ck["config"])
    elif (run_dir / "config.yaml").is_file():
        cfg = OmegaConf.load(run_dir / "config.yaml")
    else:
        raise FileNotFoundError(f"{path} has no config and {run_dir / 'config.yaml'} is missing")
    source = {"run_dir": str(run_dir.resolve()), "checkpoint": checkpoint, "file": path.name}
    if checkpoint == "best":
        state = ck["actor"]
        source.update(physics_step=ck.get("physics_step"), eval=ck.get("eval"))
    else:
        prefix = "actor_network_params."
        state = {k[len(prefix):]: v for k, v in ck["loss"].items() if k.startswith(prefix)}
        if not state:
            raise KeyError(f"{path}: no '{prefix}*' entries in the SACLoss state dict")
        counters = ck.get("counters", {})
        source.update(physics_step=counters.get("physics"), decisions=counters.get("decisions"))
    return cfg, state, source


def build_actor(cfg, state=None):
    """(env, actor) built as the training loop builds them, with `state` loaded if given."""
    from parl.agents.sac import make_actor_critic
    from parl.config import env_kwargs
    from parl.envs.factory import make_env

    env = make_env(**env_kwargs(cfg))
    actor, _ = make_actor_critic(env, list(cfg.algo.hidden_sizes))
    if state is not None:
        actor.load_state_dict(state)
    actor.eval()
    return env, actor


def plain_policy(actor) -> DeterministicPolicy:
    """The actor's network as a plain nn.Module (copies of its layers), deterministic head."""
    from tensordict.nn.distributions import NormalParamExtractor
    from torchrl.modules.distributions import TanhNormal

    net = actor.module[0].module
    prob = actor.module[-1]
    if not (isinstance(net, nn.Sequential) and isinstance(net[-1], NormalParamExtractor)):
        raise TypeError(f"unexpected actor network {type(net).__name__}: expected Sequential(MLP, NormalParamExtractor)")
    if prob.distribution_class is not TanhNormal:
        raise TypeError(f"unexpected distribution {prob.distribution_class.__name__}: expected TanhNormal")
    kw = dict(prob.distribution_kwargs)
    if kw.get("tanh_loc", False):
        raise ValueError("TanhNormal(tanh_loc=True) is not supported by the exporter (parl's actor uses tanh_loc=False)")
    mlp = net[0]
    layers = nn.Sequential(*[copy.deepcopy(m) for m in mlp.children()])
    action_dim = [m for m in layers if isinstance(m, nn.Linear)][-1].out_features // 2
    return DeterministicPolicy(layers, action_dim, kw.get("low", -1.0), kw.get("high", 1.0),
                               kw.get("safe_tanh", True)).eval()


def actor_deterministic(actor, obs: torch.Tensor) -> torch.Tensor:
    """The training actor's action under ExplorationType.DETERMINISTIC (TorchRL's own path)."""
    from tensordict import TensorDict
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        td = TensorDict({"observation": obs}, batch_size=obs.shape[:-1])
        return actor(td)["action"]


# -- the spec -----------------------------------------------------------------------------------
def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, (np.ndarray, torch.Tensor)):
        return _jsonable(np.asarray(x).tolist())
    if isinstance(x, (np.floating, float)):
        x = float(x)
        return x if np.isfinite(x) else None
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.bool_,)):
        return bool(x)
    return x


_EXTRA_DEFINITIONS = {
    "apf_offsets": "last_action[0:3(N+1)] / action.length_scale (attractor offsets now applied, m -> normalized)",
    "prev_action": "2 (last_action - low) / (high - low) - 1 (the physical action now applied, normalized)",
    "stiffness": "prev_action[3:6] (normalized stiffness K now applied)",
    "damping_ratio": "prev_action[6:9] (normalized damping ratio now applied)",
}


def policy_spec(cfg, env, policy: DeterministicPolicy, source: dict) -> dict:
    """Everything the runtime needs, as plain JSON (see the module docstring)."""
    from omegaconf import OmegaConf

    from parl.config import env_kwargs, interface_kwargs

    base = env.base_env
    iface, sim, bounds, sc = base.interface, base.sim, base.bounds, base.obs_scale
    gains = sim.controller.gains
    dt = sim.dt
    name, iface_kw = interface_kwargs(cfg)
    task = env_kwargs(cfg)["task"]
    extra_dims = iface.extra_observation_dims()
    # The task's robot-state entries (parl.tasks.peg_in_hole, what the env and the runtime write),
    # then the action now applied.
    scales = state_observation_scales(sc, bounds.v_max)
    state_keys = {e.key: (e.dim, e.definition, scales[e.key], e.unit) for e in STATE_OBSERVATIONS}
    state_keys["last_action"] = (iface.action_dim, "the physical action now applied", None, "physical")
    layout, off = [], 0
    for k in iface.obs_keys:
        if k in extra_dims:
            entry = {"key": k, "dim": extra_dims[k], "source": "last_action",
                     "definition": _EXTRA_DEFINITIONS.get(k, "interface.extra_observations(last_action)")}
            if k == "apf_offsets":
                entry["scale"] = iface.length_scale
        elif k in state_keys:
            d, definition, scale, unit = state_keys[k]
            entry = {"key": k, "dim": d, "source": "robot_state", "definition": definition, "scale": scale,
                     "unit": unit}
        else:
            raise KeyError(f"observation key {k!r} of interface {name!r} has no known definition")
        entry["offset"] = off
        off += entry["dim"]
        layout.append(entry)
    obs_dim = int(env.observation_spec["observation"].shape[-1])
    if off != obs_dim:
        raise RuntimeError(f"observation layout sums to {off}, the env's observation has {obs_dim}")
    top = sim.scene.nominal_hole_pos
    return _jsonable({
        "format": SPEC_FORMAT,
        "policy": {
            "file": POLICY_FILE, "kind": "torchscript", "input": "observation", "input_dim": obs_dim,
            "input_dtype": "float32", "output_dim": policy.action_dim, "output_dtype": "float32",
            "output": "deterministic normalized action in [-1, 1]: clamp(tanh(loc), -(1 - 1e-6), 1 - 1e-6), "
                      "loc = first half of the MLP output (TanhNormal.deterministic_sample, TorchRL "
                      f"{versions().get('torchrl')})",
            "hidden_sizes": list(cfg.algo.hidden_sizes),
        },
        "interface": {
            "name": name, "kwargs": iface_kw, "action_dim": iface.action_dim,
            "low": iface.low, "high": iface.high, "initial_action": iface.initial_action(),
            "decode": "t = (clip(a, -1, 1) + 1) / 2; x = clip(low (1 - t) + high t, low, high)",
            "variable_impedance": name == "vices",
        },
        "timing": {
            "physics_dt_s": dt, "decision_period_s": iface.decision_steps * dt,
            "reference_period_s": iface.ref_every * dt, "decision_steps": iface.decision_steps,
            "ref_every": iface.ref_every, "command_period_s": 0.01,
            "note": "command_period_s is the robot contract (parl.deploy.robot): state read and command at "
                    "100 Hz, the robot's 1 kHz impedance controller tracks the commanded equilibrium",
        },
        "observation": {
            "dim": obs_dim, "dtype": "float32", "keys": layout,
            "scales": {"length": sc.length, "force": sc.force, "torque": sc.torque, "v_max": bounds.v_max},
        },
        "reference": {
            "v_max": bounds.v_max, "l_max": bounds.l_max,
            "workspace": {
                "frame": "task frame (the simulation's world axes: z up, against gravity), offsets in m from "
                         "the nominal hole top (centre of the hole opening on the block's top surface)",
                "low": sim.ws_low - top, "high": sim.ws_high - top,
            },
            "goal_depth": task.goal_depth, "start_height": task.start_height,
            "goal": "goal = hole top - goal_depth * z: the peg tip goal_depth below the top surface on the hole axis",
            "sim_nominal_hole_top": top,
            "applies": list(iface.reference_bounds),
            "integration": bounds.integration,
            "law": "at each reference update (reference_period_s): v = law(p); then "
                   + ("at every control tick (dt = physics_dt_s, v held between updates) " if bounds.integration == "tick"
                      else "once per update (dt = reference_period_s) ")
                   + "x_new = proj_X(clamp_lead(x_d + dt sat_vmax(v), p, l_max)); xdot_d = sat_vmax((x_new - x_d) / dt) "
                   "(the target's actual motion, saturated; = sat_vmax(v) while no constraint is active); "
                   "x_d = x_new. sat_vmax and clamp_lead only where 'applies' names v_max / l_max, proj_X always "
                   "(parl.control.reference.BoundedReference). Robot side (parl.deploy.robot): integration "
                   "'tick' -- the 1 kHz controller moves its equilibrium linearly to each commanded x_d over "
                   "the command period; 'update' -- it holds the commanded x_d",
        },
        "controller": {**dataclasses.asdict(gains), "damping": gains.damping(),
                       "law": "F = K (x_d - p) + D (xdot_d - v), D = 2 zeta sqrt(K m_eff)"},
        "task": dataclasses.asdict(task),
        "source": source,
        "run_config": OmegaConf.to_container(cfg, resolve=True),
        "versions": versions(),
    })


# -- export -------------------------------------------------------------------------------------
def export(run_dir, checkpoint: str = "best", out=None, check_samples: int = 256) -> Path:
    """Write policy.pt and policy.json for a run's checkpoint; returns the output directory."""
    run_dir = Path(run_dir)
    out = Path(out) if out is not None else run_dir / f"export_{checkpoint}"
    cfg, state, source = load_run(run_dir, checkpoint)
    env, actor = build_actor(cfg, state)
    policy = plain_policy(actor)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=r"`torch\.jit\.", category=DeprecationWarning)
        scripted = torch.jit.script(policy)
    obs_dim = int(env.observation_spec["observation"].shape[-1])
    gen = torch.Generator().manual_seed(0)
    obs = 3.0 * torch.randn(check_samples, obs_dim, generator=gen)
    ref = actor_deterministic(actor, obs)
    with torch.no_grad():
        got = scripted(obs)
    err = float((got - ref).abs().max())
    if not err <= _EXPORT_ATOL:
        raise RuntimeError(f"exported policy differs from the actor by {err:.3g} > {_EXPORT_ATOL}; nothing written")
    spec = policy_spec(cfg, env, policy, source)
    spec["policy"]["export_check"] = {"samples": check_samples, "max_abs_error": err}
    text = json.dumps(spec, indent=2, allow_nan=False)
    out.mkdir(parents=True, exist_ok=True)
    tmp = out / (POLICY_FILE + ".tmp")
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=r"`torch\.jit\.", category=DeprecationWarning)
        torch.jit.save(scripted, str(tmp), _extra_files={SPEC_FILE: text})
    tmp.replace(out / POLICY_FILE)
    (out / SPEC_FILE).write_text(text + "\n")
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m parl.export", description=__doc__.split("\n\n")[0])
    p.add_argument("run_dir", help="a parl run directory (with best.pt / checkpoint.pt)")
    p.add_argument("--checkpoint", choices=sorted(CHECKPOINTS), default="best",
                   help="best: best.pt (best evaluation); last: checkpoint.pt (latest)")
    p.add_argument("--out", default=None, help="output directory (default: <run_dir>/export_<checkpoint>)")
    args = p.parse_args(argv)
    try:
        out = export(args.run_dir, args.checkpoint, args.out)
    except (FileNotFoundError, KeyError, ValueError, TypeError, RuntimeError) as e:
        print(f"parl.export: {e}", file=sys.stderr)
        return 2
    spec = json.loads((out / SPEC_FILE).read_text())
    print(f"parl.export: {spec['interface']['name']} policy ({spec['observation']['dim']} -> "
          f"{spec['policy']['output_dim']}) from {args.run_dir} [{args.checkpoint}] -> {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
