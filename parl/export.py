"""Export a trained policy as a self-contained artifact for the robot side.

    python -m parl.export <run dir> [--checkpoint best|last] [--out DIR]

writes DIR (default: <run dir>/export_<checkpoint>/):

  policy.safetensors
               the network's weights as data (parl.deploy.weights: the safetensors layout, float32),
               its metadata "policy.json.sha256" naming the policy.json it belongs to. With
               policy.json "policy.network" (the layer kinds and sizes) it is what the runtime loads
               (parl.deploy.runtime.load_artifact): nothing in it is unpickled or executed.
  policy.pt2   the same network as a torch.export program (torch.export.save): `observation`
               (B, D) float32 -> the learner's deterministic normalized action (B, A) in [-1, 1],
               B dynamic (>= 1), with policy.json embedded (extra file "policy.json"), for a C++
               robot PC (AOTInductor). torch.export.load unpickles parts of the archive, so parl's
               runtime never calls it; it only reads the embedded policy.json (a zip member) and
               refuses an archive whose copy differs from the policy.json beside it.
  policy.json  what the runtime needs besides the network: the task (its name, its parameters
               and, for a task defined outside parl, its class: the runtime builds the
               observation with that task's observer, parl.tasks.registry.task_observer),
               interface name and kwargs, physical action bounds and the decoding, decision and
               reference periods, the observation layout (keys in order, dims, offsets, scales),
               the reference bounds (v_max, l_max, which of them apply to the interface,
               workspace box relative to the task frame's origin, e.g. peg-in-hole's nominal hole
               top), the target integration rule (tick | update), the controller gains, the
               source run and checkpoint, and the torch/TorchRL/parl versions.

The exported module is the learner's `deterministic_policy()` (parl.agents.learner: for SAC the
TanhNormal actor's deterministic head, parl.agents.deterministic); the exporter knows nothing
else of the learner. It checks the exported program and the network the runtime rebuilds from
policy.json + policy.safetensors against the learner's TorchRL policy under
ExplorationType.DETERMINISTIC on random observations and refuses to write an artifact where
either differs by more than 1e-6. Why torch.export: torch 2.13 deprecates TorchScript; an exported
program is a graph of ATen operators (here Linear, the activation, tanh, clamp) that torch loads
without the Python classes that built it (a C++ robot PC compiles it with AOTInductor).
"""
from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import sys
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf
from tensordict import TensorDict
from torchrl.envs.utils import ExplorationType, set_exploration_type

from parl import code_trust
from parl.agents.deterministic import build_deterministic_policy, network_description
from parl.config import env_kwargs, interface_kwargs
from parl.deploy.runtime import POLICY_FILE, SPEC_FILE, SPEC_FORMAT, SPEC_HASH_KEY, WEIGHTS_FILE
from parl.deploy.weights import write_weights
from parl.provenance import versions
from parl.training.checkpoint import CHECKPOINTS, load_run_policy

_EXPORT_ATOL = 1e-6


# -- the source run -----------------------------------------------------------------------------
class NotExportable(ValueError):
    """The run's task has no policy a robot could run (no robot-state observer); nothing exported."""


def checkpoint_source(run_dir, checkpoint: str, ck: dict) -> dict:
    """policy.json "source": the run dir, the checkpoint (best | last) and its file, and where in
    training it was taken."""
    file = CHECKPOINTS.get(checkpoint, Path(checkpoint).name)
    source = {"run_dir": str(Path(run_dir).resolve()), "checkpoint": checkpoint if checkpoint in CHECKPOINTS else file,
              "file": file}
    if "actor" in ck:   # best.pt or a candidates/ file: the evaluation it was kept for
        source.update(physics_step=ck.get("physics_step"), eval=ck.get("eval"))
    else:
        counters = ck.get("counters", {})
        source.update(physics_step=counters.get("physics"), decisions=counters.get("decisions"))
    return source


def actor_deterministic(actor, obs: torch.Tensor) -> torch.Tensor:
    """A TorchRL policy's action under ExplorationType.DETERMINISTIC (TorchRL's own path)."""
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        td = TensorDict({"observation": obs}, batch_size=obs.shape[:-1])
        return actor(td)["action"]


def export_program(module: torch.nn.Module, obs_dim: int) -> torch.export.ExportedProgram:
    """`module` as a torch.export program over observations (B, obs_dim), B dynamic."""
    batch = torch.export.Dim("batch", min=1)
    with torch.no_grad():
        return torch.export.export(module.eval(), (torch.zeros(2, obs_dim),),
                                   dynamic_shapes={"observation": {0: batch}})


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


def task_block(cfg, name: str, task_cfg) -> dict:
    """policy.json "task": the task's name, the class a task defined outside parl was imported from
    (env.task.cls; the runtime imports it only where the user allows it, parl.code_trust) and its
    parameters (the config's fields)."""
    cls = OmegaConf.select(cfg, "env.task.cls", default=None)
    return {"name": name, **({"cls": str(cls)} if cls else {}), **dataclasses.asdict(task_cfg)}


def policy_spec(cfg, env, description: dict, source: dict) -> dict:
    """Everything the runtime needs, as plain JSON (see the module docstring)."""
    base = env.base_env
    iface, sim, bounds, sc = base.interface, base.sim, base.bounds, base.obs_scale
    gains = sim.controller.gains
    dt = sim.dt
    name, iface_kw = interface_kwargs(cfg)
    task = env_kwargs(cfg)["task"]
    extra_dims = iface.extra_observation_dims()
    # The task's robot-state entries (its StateObserver: what the env and the runtime write), then
    # the action now applied.
    observer = base.task.state_observer
    if observer is None:
        raise NotExportable(f"task {base.task.name!r}: {base.task.no_observer_reason}: the robot runtime could "
                            "not build its observation; nothing exported")
    scales = observer.scales(sc, sc.velocity_scale(bounds.v_max))
    state_keys = {e.key: (e.dim, e.definition, scales[e.key], e.unit) for e in base.task.state_observations}
    state_keys["last_action"] = (iface.action_dim, "the physical action now applied", None, "physical")
    layout, off = [], 0
    for k in iface.obs_keys:
        if k in extra_dims:
            entry = {"key": k, "dim": extra_dims[k], "source": "last_action", **iface.describe_observation(k)}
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
    top = base.task.frame_origin
    return _jsonable({
        "format": SPEC_FORMAT,
        "policy": {
            "file": WEIGHTS_FILE, "kind": "mlp weights (safetensors) + policy.network", "program": POLICY_FILE,
            "input": "observation", "input_dim": obs_dim,
            "input_shape": "(B, input_dim), B >= 1", "input_dtype": "float32", "output_dtype": "float32",
            **description,
        },
        "interface": {
            "name": name, "kwargs": iface_kw, "action_dim": iface.action_dim,
            "low": iface.low, "high": iface.high, "initial_action": iface.initial_action(),
            "decode": "t = (clip(a, -1, 1) + 1) / 2; x = clip(low (1 - t) + high t, low, high)",
            "variable_impedance": iface.variable_impedance,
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
            "scales": {"length": sc.length, "force": sc.force, "torque": sc.torque,
                       "velocity": sc.velocity_scale(bounds.v_max)},
            # the training F/T sensor's axes (columns) in the task frame at the start orientation: a
            # robot's wrench is re-expressed in them (parl.deploy.sensor_frame)
            "sensor_axes": sim.sensor_axes,
        },
        "reference": {
            "v_max": bounds.v_max, "l_max": bounds.l_max,
            "workspace": {
                "frame": "task frame (the simulation's world axes: z up, against gravity), offsets in m from "
                         + base.task.frame_description,
                "low": sim.ws_low - top, "high": sim.ws_high - top,
            },
            **base.task.export_reference(),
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
        "task": task_block(cfg, base.task.name, task),
        "source": source,
        "run_config": OmegaConf.to_container(cfg, resolve=True),
        "versions": versions(),
    })


# -- export -------------------------------------------------------------------------------------
def export(run_dir, checkpoint: str = "best", out=None, check_samples: int = 256) -> Path:
    """Write policy.json, policy.safetensors and policy.pt2 for a run's checkpoint (the env and learner of
    parl.training.checkpoint.load_run_policy); returns the output directory."""
    run_dir = Path(run_dir)
    if checkpoint not in CHECKPOINTS and not Path(checkpoint).is_file():
        raise ValueError(f"checkpoint={checkpoint!r}: allowed: {sorted(CHECKPOINTS)} or the path of a .pt file")
    out = Path(out) if out is not None else run_dir / f"export_{checkpoint if checkpoint in CHECKPOINTS else Path(checkpoint).stem}"
    rp = load_run_policy(run_dir, checkpoint)
    cfg, env, learner = rp.cfg, rp.env, rp.learner
    source = checkpoint_source(run_dir, checkpoint, rp.ck)
    obs_dim = int(env.observation_spec["observation"].shape[-1])
    module = learner.deterministic_policy()
    network, tensors = network_description(module)
    program = export_program(module, obs_dim)
    rebuilt = build_deterministic_policy(network, tensors, obs_dim)
    gen = torch.Generator().manual_seed(0)
    obs = 3.0 * torch.randn(check_samples, obs_dim, generator=gen)
    ref = actor_deterministic(learner.policy, obs)
    with torch.no_grad():
        got, got_rebuilt = program.module()(obs), rebuilt(obs)
    err = max(float((got - ref).abs().max()), float((got_rebuilt - ref).abs().max()))
    if not err <= _EXPORT_ATOL:
        raise RuntimeError(f"exported policy differs from the actor by {err:.3g} > {_EXPORT_ATOL}; nothing written")
    spec = policy_spec(cfg, env, {"output_dim": int(got.shape[-1]), **learner.export_description()}, source)
    spec["policy"]["network"] = network
    spec["policy"]["export_check"] = {"samples": check_samples, "max_abs_error": err}
    write_artifact(out, spec, tensors, program)
    return out


def write_artifact(out, spec: dict, tensors: dict, program=None) -> None:
    """policy.json, policy.safetensors (naming policy.json's sha256) and, with `program`,
    policy.pt2 (policy.json embedded) into `out`; each file replaced atomically."""
    text = json.dumps(spec, indent=2, allow_nan=False) + "\n"
    digest = hashlib.sha256(text.encode()).hexdigest()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    tmp = out / ("tmp." + WEIGHTS_FILE)
    write_weights(tmp, tensors, {SPEC_HASH_KEY: digest})
    tmp.replace(out / WEIGHTS_FILE)
    if program is not None:
        tmp = out / ("tmp." + POLICY_FILE)   # torch.export.save wants the .pt2 suffix
        torch.export.save(program, str(tmp), extra_files={SPEC_FILE: text})
        tmp.replace(out / POLICY_FILE)
    else:
        (out / POLICY_FILE).unlink(missing_ok=True)
    tmp = out / ("tmp." + SPEC_FILE)
    tmp.write_text(text)
    tmp.replace(out / SPEC_FILE)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m parl.export", description=__doc__.split("\n\n")[0])
    p.add_argument("run_dir", help="a parl run directory (with best.pt / checkpoint.pt)")
    p.add_argument("--checkpoint", choices=sorted(CHECKPOINTS), default="best",
                   help="best: best.pt (best evaluation); last: checkpoint.pt (latest)")
    p.add_argument("--out", default=None, help="output directory (default: <run_dir>/export_<checkpoint>)")
    code_trust.add_argument(p)
    args = p.parse_args(argv)
    code_trust.apply_arguments(args)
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
