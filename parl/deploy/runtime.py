"""The control-side loop: an exported policy (parl.export) driving a robot at 100 Hz.

    runtime = PolicyRuntime("outputs/runs/<run>/export_best", goal_hat=estimate,
                            safety=load_safety("cell.json"), workspace_origin=hole_top)
    while not finished:
        x_d, xdot_d, K, D = runtime.tick(robot.read_state())
        robot.command(x_d, xdot_d, K, D)

Each `tick(state)`:
  0. for a task whose target moves with the robot state (surface following: it leads the tip along
     the estimated path), moves it from this state as the task's kernel did in training
     (StateObserver.target: the same rule in numpy, at the command period instead of every 1 ms);
  1. at the interface's decision rate (every 2 s for APF, 16 ms for the baselines), builds the
     observation exactly as the training env does (policy.json "observation": the task's
     robot-state entries, written by the task's own StateObserver, peg-in-hole's goal_rel, wrench
     and tcp_vel, then the interface's own entries derived from the physical action now applied),
     queries the exported policy (torch.export) for the deterministic normalized action and decodes it with
     the interface's numpy `decode` (`begin_decision`);
  2. evaluates the interface's numpy reference law at the measured tip
     (`desired_velocity`: the APF field g_v F_APF(p), or the commanded velocity) with the
     LawContext the training env gives it too (parl.interfaces.context): the goal estimate and
     the translational gains, built here from the goal estimate and policy.json "controller";
  3. runs the BoundedReference over the command period (saturate to v_max, integrate, clamp to
     the lead ball l_max around the tip, project into the workspace box; v_max and l_max only
     where policy.json reference.applies names them, as in training) and returns the bounded
     equilibrium at the end of the period (x_d, xdot_d) and, for an interface that declares
     `variable_impedance` (VICES), the gains (K, D) its law set; otherwise None, None (the
     robot keeps its own gains).

Target integration (policy.json reference.integration, the training env's env.bounds.integration).
"tick": in training the target advanced at every 1 ms tick from the latest reference velocity; on
the robot side the 1 kHz controller moves its equilibrium from where it is to each commanded x_d
along a straight line over the command period, i.e. at (x_d - x_prev) / period, which is xdot_d
whenever no bound was active -- the equilibrium is continuous (no step over v_max * 1 ms while
the lead bound is inactive) and ends each period where the runtime's reference is, so the two
never drift apart. "update": the robot holds each commanded x_d for the period (the training
target jumped once per update). `PolicyRuntime.integration` says which; run_robot_episode refuses a
robot whose `integration` differs. Artifacts written before the field existed are "update".

Timing. The cell owns time as well as space: the runtime runs at the robot's own control period
(`command_period`: the adapter's, `SimRobot.command_period` / `FrankyRobot.command_period`,
default the contract's 10 ms), never at a period a policy file states. A policy.json whose
timing.command_period_s differs is refused (a file could otherwise integrate the bounded
reference over a longer period than the robot's and move the equilibrium faster than v_max
while every xdot_d reads v_max), and run_robot_episode refuses a robot whose period differs;
every command's displacement from the previous one is checked against v_max * period.
The reference runs at the command period (10 ms), which is APF's reference period, so
for APF (decisions every 200 ticks) the runtime reproduces the training env's schedule exactly
(with integration "tick": exactly while no bound is active inside a period -- the runtime applies
the lead bound and X at the command instants, the training env at every tick).
The baselines were trained with one reference update per 16 ms decision: at a 10 ms command
period their decisions are taken on the first tick at or after each multiple of 16 ms (10 or 20 ms
apart, 62.5 Hz on average) and the reference integrates at 10 ms; `exact_timing` tells which case
applies. A robot whose control period is 16 ms gets the training schedule, for a policy file
written for such a robot (timing.command_period_s 0.016).

States. `check_state` believes only plausible states, before the policy sees them: finite and
well-formed, the wrench, the tip speed and (where reported) the joint states within the cell's
and the arm's plausibility bounds (parl.deploy.safety.implausible), the robot clock advancing
per tick by at least half the robot's period (a slower clock is not the robot's present) and by
at most the cell's command_timeout, the tip moving at most max_tip_jump.

The wrench's axes. A policy learns the lateral force and torque in its training sensor's axes
(policy.json observation.sensor_axes; files without it: parl's Panda scene's); a robot whose
sensor is mounted otherwise states its axes (`sensor_axes`), and the policy and the task's target
read its wrench re-expressed in the training axes (parl.deploy.sensor_frame). The safety checks
read the robot's own wrench (its magnitude is the same in any axes).

Loading trusts nothing the artifact says (load_artifact): policy.json is parsed as JSON (NaN and
Infinity refused), the weights are read as raw float32 bytes (parl.deploy.weights, the safetensors
layout) into an architecture built from a fixed set of layer kinds, the three files must be one
export (sha256 of policy.json in the weights file and inside policy.pt2), the interface is taken
from the registry only, and the safety bounds are the robot owner's (parl.deploy.safety), only
tightened by the policy's. torch.export.load is never called: it unpickles parts of the archive.

The task. policy.json "task" names the task and its parameters (parl.export); the observation is
built by that task's StateObserver (parl.tasks.base), found by the name in the task registry
(parl.tasks.registry.task_observer): a task parl ships, one registered in this process, or a task
defined outside parl whose class policy.json names in task.cls, imported only where the user
allowed its module (parl.code_trust, --allow-code); a name read from a file imports nothing else.
A policy.json without a task name (exported before policy files named their task) is read as
peg_in_hole, with a note (`PolicyRuntime.notes`, and a warning).

Imports: numpy, torch (to run the rebuilt network), json, parl.control, the numpy half of
parl.interfaces and the tasks' numpy observers; no TorchRL, Hydra, MuJoCo or gymnasium
(tests/test_deploy.py).
"""
from __future__ import annotations

import hashlib
import json
import math
import warnings
import zipfile
from pathlib import Path

import numpy as np
import torch

from parl.agents.deterministic import build_deterministic_policy
from parl.control.gains import TranslationalGains
from parl.control.reference import BoundedReference
from parl.deploy.robot import COMMAND_PERIOD, RobotState, SafetyStop
from parl.deploy.safety import DeploymentSafety, effective_limits, implausible
from parl.deploy.sensor_frame import PARL_PANDA_SENSOR_AXES, WrenchFrame, sensor_axes
from parl.deploy.weights import read_weights
from parl.interfaces import LawContext, get_interface
from parl.interfaces.base import INTERFACES, _path, check_reference_bounds
from parl.tasks.base import ObsScale
from parl.tasks.registry import DEFAULT_TASK, task_observer

POLICY_FILE = "policy.pt2"            # torch.export program (for C++ / AOTInductor); never loaded here
WEIGHTS_FILE = "policy.safetensors"   # the network's weights as data (parl.deploy.weights)
SPEC_FILE = "policy.json"
# /3: the runtime rebuilds the network from policy.json policy.network + policy.safetensors (no
# unpickling); /2 artifacts held only the torch.export program, /1 TorchScript (policy.pt).
SPEC_FORMAT = "parl-policy/3"
SPEC_HASH_KEY = "policy.json.sha256"  # the weights file's metadata: the policy.json it belongs to
_MAX_SPEC_BYTES = 16 << 20
# A state's clock must advance by at least this fraction of the robot's period per tick: every
# adapter returns from `command` one period later on the robot's clock (a real one waits for it).
MIN_CLOCK_ADVANCE = 0.5


def _no_constant(name: str):
    raise ValueError(f"{SPEC_FILE}: {name} is not a number; a bound or setting must be finite")


def _parse_spec(raw: bytes, where) -> dict:
    try:
        spec = json.loads(raw.decode("utf-8"), parse_constant=_no_constant)
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ValueError(f"{where}: not a JSON policy description ({e})") from None
    if not isinstance(spec, dict):
        raise ValueError(f"{where}: not a JSON object")
    if spec.get("format") != SPEC_FORMAT:
        raise ValueError(f"{where}: format {spec.get('format')!r}; this runtime reads {SPEC_FORMAT!r} "
                         "(re-export the run: python -m parl.export <run dir>)")
    return spec


def _spec_bytes(artifact_dir) -> bytes:
    path = Path(artifact_dir) / SPEC_FILE
    if not path.is_file():
        raise FileNotFoundError(f"{path}: not found (write it with python -m parl.export <run dir>)")
    if path.stat().st_size > _MAX_SPEC_BYTES:
        raise ValueError(f"{path}: {path.stat().st_size} bytes; allowed: <= {_MAX_SPEC_BYTES}")
    return path.read_bytes()


def load_spec(artifact_dir) -> dict:
    """policy.json as plain data (NaN / Infinity refused; its format checked)."""
    return _parse_spec(_spec_bytes(artifact_dir), Path(artifact_dir) / SPEC_FILE)


def embedded_spec(program_path) -> bytes:
    """The policy.json copy inside a torch.export archive, read as a zip member (no unpickling)."""
    try:
        with zipfile.ZipFile(program_path) as z:
            names = [n for n in z.namelist() if n.endswith("/extra/" + SPEC_FILE)]
            if len(names) != 1:
                raise ValueError(f"{program_path}: {len(names)} embedded {SPEC_FILE} copies; allowed: 1")
            if z.getinfo(names[0]).file_size > _MAX_SPEC_BYTES:
                raise ValueError(f"{program_path}: embedded {SPEC_FILE} larger than {_MAX_SPEC_BYTES} bytes")
            return z.read(names[0])
    except zipfile.BadZipFile as e:
        raise ValueError(f"{program_path}: not a torch.export archive ({e})") from None


def load_artifact(artifact_dir) -> tuple[dict, torch.nn.Module]:
    """(policy.json, the policy network) of an exported artifact, loaded as data only: the JSON
    spec, the weights file (parl.deploy.weights: a JSON header and raw float32 bytes) and the
    architecture the spec describes (parl.agents.deterministic.build_deterministic_policy, built
    from a fixed set of layer kinds). Refuses (ValueError) a weights file or a policy.pt2 whose
    policy.json copy differs from the one beside it: the three files must be one export."""
    d = Path(artifact_dir)
    raw = _spec_bytes(d)
    spec = _parse_spec(raw, d / SPEC_FILE)
    digest = hashlib.sha256(raw).hexdigest()
    wpath = d / WEIGHTS_FILE
    if not wpath.is_file():
        raise FileNotFoundError(f"{wpath}: not found (re-export the run: python -m parl.export <run dir>)")
    tensors, meta = read_weights(wpath)
    if meta.get(SPEC_HASH_KEY) != digest:
        raise ValueError(f"{wpath} belongs to a policy.json with sha256 {meta.get(SPEC_HASH_KEY)}, the {SPEC_FILE} "
                         f"beside it has {digest}: the files were edited or mixed; refusing the policy")
    program = d / POLICY_FILE
    if program.is_file() and hashlib.sha256(embedded_spec(program)).hexdigest() != digest:
        raise ValueError(f"{program}: its embedded {SPEC_FILE} differs from {d / SPEC_FILE} (sha256 mismatch): "
                         "the files were edited or mixed; refusing the policy")
    pol = spec.get("policy", {})
    if not isinstance(pol, dict) or not isinstance(pol.get("input_dim"), int):
        raise ValueError(f"{d / SPEC_FILE}: policy.input_dim missing or not an integer")
    return spec, build_deterministic_policy(pol.get("network"), tensors, pol["input_dim"])


def load_policy(artifact_dir) -> torch.nn.Module:
    """The exported policy as a callable module: observation (B, D) float32 -> action (B, A)."""
    return load_artifact(artifact_dir)[1]


def _bound(spec_path: str, value, positive: bool = True) -> float:
    """A finite number from policy.json (> 0 unless positive=False); ValueError naming it."""
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or (positive and not value > 0):
        raise ValueError(f"{SPEC_FILE} {spec_path}={value!r}: allowed: a finite number" + (" > 0" if positive else ""))
    return float(value)


def _box(spec_path: str, value) -> np.ndarray:
    try:
        a = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        a = None
    if a is None or a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{SPEC_FILE} {spec_path}={value!r}: allowed: 3 finite numbers (m)")
    return a


def _registered_interface(it: dict):
    """The interface policy.json names, built only from the registry: a name read from a file
    never imports a module (interface.kwargs.cls must be absent or the class registered under
    that name in this process, e.g. by the owner's own import or pytest --interface)."""
    name = it.get("name")
    kwargs = dict(it.get("kwargs") or {})
    cls = kwargs.pop("cls", None)
    if name not in INTERFACES:
        raise ValueError(f"{SPEC_FILE} interface.name={name!r}: not a registered interface; allowed: "
                         f"{sorted(INTERFACES)} (the runtime imports no module a policy file names)")
    if cls is not None and cls != _path(INTERFACES[name]):
        raise ValueError(f"{SPEC_FILE} interface.kwargs.cls={cls!r}: the registered {name!r} is "
                         f"{_path(INTERFACES[name])}; the runtime imports no module a policy file names")
    return get_interface(name, **kwargs)


def _task_of(spec: dict) -> tuple[str, str | None, dict, list[str]]:
    """(task name, task.cls or None, task parameters, notes) of policy.json "task"; a file without a
    task name (exported before policy files named their task) is peg-in-hole's, with a note."""
    t = spec.get("task", {})
    if not isinstance(t, dict):
        raise ValueError(f"{SPEC_FILE} task={t!r}: allowed: an object with the task's name and parameters")
    params = {k: v for k, v in t.items() if k not in ("name", "cls")}
    cls = t.get("cls")
    if cls is not None and not isinstance(cls, str):
        raise ValueError(f"{SPEC_FILE} task.cls={cls!r}: allowed: a dotted class path")
    if "name" in t:
        return t["name"], cls, params, []
    note = (f"{SPEC_FILE} names no task (exported before policy files named their task): read as "
            f"{DEFAULT_TASK!r}, the only task parl had then")
    return DEFAULT_TASK, cls, params, [note]


def _robot_period(command_period, file_period: float) -> float:
    """The runtime's period: the robot's (command_period, default COMMAND_PERIOD); ValueError
    when it is not a positive number or policy.json timing.command_period_s differs from it."""
    p = COMMAND_PERIOD if command_period is None else command_period
    if isinstance(p, bool) or not isinstance(p, (int, float)) or not (math.isfinite(p) and p > 0):
        raise ValueError(f"command_period={command_period!r}: allowed: the robot's control period, a finite number > 0 s")
    if abs(file_period - p) > 1e-9:
        raise ValueError(f"{SPEC_FILE} timing.command_period_s={file_period!r} s differs from the robot's control "
                         f"period {float(p)!r} s: the runtime runs at the robot's period, never a file's; allowed: "
                         f"{float(p)!r}")
    return float(p)


def _vec(name: str, v, n: int = 3) -> np.ndarray:
    a = np.array(v, dtype=np.float64)
    if a.shape != (n,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: {np.asarray(v).tolist()}; allowed: {n} finite values")
    return a


class PolicyRuntime:
    """Exported policy + interface law + bounded reference, ticked at the command rate.

    artifact_dir      a directory written by parl.export (policy.json, policy.safetensors; policy.pt2).
    goal_hat          (3,) m, task frame: the task's estimated goal at the episode's start
                      (peg-in-hole: the hole top's centre, policy.json task.goal_depth below it,
                      fixed for the episode; surface following: the estimated path start,
                      task.press_depth below the estimated surface, from which the target moves
                      along the task frame's +x as the tip progresses in contact: `goal`).
    safety            the deployment's bounds (parl.deploy.safety.DeploymentSafety), given by the
                      robot owner; the policy's trained bounds only tighten them (`limits`).
    workspace_origin  (3,) m, task frame: the task frame's origin the policy's workspace box is
                      placed around (policy.json reference.workspace is relative to it; peg-in-hole:
                      the nominal hole top). Default: the task observer's estimate from goal_hat
                      (peg-in-hole: goal_hat + goal_depth z); required for a task that gives none.
    command_period    s, the robot's own control period (the adapter's `command_period`; default
                      the contract's COMMAND_PERIOD, 10 ms). policy.json timing.command_period_s
                      must equal it (ValueError otherwise): the file never sets the period.
    sensor_axes       (3, 3) the robot's F/T sensor axes in the task frame (columns; the adapter's
                      `sensor_axes`, which run_robot_episode applies with `use_sensor_axes`); None:
                      mounted as the policy's training sensor. The wrench the policy and the task's
                      target read is re-expressed in policy.json observation.sensor_axes
                      (parl.deploy.sensor_frame).

    Every `tick` checks its state (`check_state`: plausible, before the policy sees it) and its
    own command against `limits` (x_d in the box, ||xdot_d|| <= v_max, the displacement from the
    previous command <= v_max * period, the lead <= l_max, the gains against k_max / d_max) and
    raises SafetyStop (one line) instead of returning anything that fails.
    """

    def __init__(self, artifact_dir, goal_hat, *, safety: DeploymentSafety, workspace_origin=None,
                 command_period: float | None = None, sensor_axes=None):
        if not isinstance(safety, DeploymentSafety):
            raise TypeError(f"safety: a parl.deploy.safety.DeploymentSafety (the robot owner's bounds), "
                            f"got {type(safety).__name__}")
        self.artifact_dir = Path(artifact_dir)
        self.safety = safety
        self.spec, self.policy = load_artifact(self.artifact_dir)
        try:
            self._configure(self.spec, goal_hat, workspace_origin, command_period)
        except (KeyError, TypeError, IndexError) as e:
            raise ValueError(f"{self.artifact_dir / SPEC_FILE}: missing or malformed entry ({type(e).__name__}: {e}); "
                             "re-export the run: python -m parl.export <run dir>") from None
        self.use_sensor_axes(sensor_axes)
        self.reset()

    def _configure(self, spec, goal_hat, workspace_origin, command_period) -> None:
        self.task_name, cls_path, params, self.notes = _task_of(spec)
        for note in self.notes:
            warnings.warn(note, stacklevel=3)
        self.observer = task_observer(self.task_name, cls_path, field=f"{SPEC_FILE} task")(params)
        it = spec["interface"]
        self.interface = _registered_interface(it)
        obs = spec["observation"]
        self.obs_keys = [e["key"] for e in obs["keys"]]
        if tuple(self.obs_keys) != tuple(self.interface.obs_keys):
            raise ValueError(f"{SPEC_FILE}: observation keys {self.obs_keys} differ from interface "
                             f"{it['name']!r}'s {list(self.interface.obs_keys)}")
        if self.interface.action_dim != spec["policy"]["output_dim"]:
            raise ValueError(f"{SPEC_FILE}: policy output {spec['policy']['output_dim']} != action dim "
                             f"{self.interface.action_dim}")
        self.obs_dims = {e["key"]: int(e["dim"]) for e in obs["keys"]}
        self._state = self.observer.state_observations
        robot_state = {e["key"]: int(e["dim"]) for e in obs["keys"] if e.get("source") == "robot_state"}
        if robot_state != {e.key: e.dim for e in self._state if e.key in self.obs_keys}:
            raise ValueError(f"{SPEC_FILE}: robot-state observation {robot_state} differs from task "
                             f"{self.task_name!r}'s {({e.key: e.dim for e in self._state})}")
        self._state_dim = sum(e.dim for e in self._state)
        if "sensor_axes" in obs:
            self.sensor_axes = sensor_axes(obs["sensor_axes"], f"{SPEC_FILE} observation.sensor_axes")
        else:
            self.sensor_axes = PARL_PANDA_SENSOR_AXES.copy()
            self.notes.append(f"{SPEC_FILE} states no observation.sensor_axes (exported before the field): read as "
                              "parl's Panda scene's, the sensor every earlier export was trained on")
        self.obs_dim = int(obs["dim"])
        if self.obs_dim != spec["policy"]["input_dim"]:
            raise ValueError(f"{SPEC_FILE}: observation.dim {self.obs_dim} != policy.input_dim {spec['policy']['input_dim']}")
        sc = obs["scales"]
        self._scale = ObsScale(*(_bound(f"observation.scales.{k}", sc[k]) for k in ("length", "force", "torque")))
        # the tcp_vel divisor: "velocity"; artifacts exported before it was a field of its own call it "v_max"
        key = "velocity" if "velocity" in sc else "v_max"
        self._v_scale = _bound(f"observation.scales.{key}", sc[key])

        ref = spec["reference"]
        applies = check_reference_bounds(ref["applies"])
        self.interface.reference_bounds = applies
        self.integration = ref["integration"]
        if self.integration not in ("tick", "update"):
            raise ValueError(f"{SPEC_FILE}: reference.integration={self.integration!r}; allowed: tick, update")
        self.goal_hat = _vec("goal_hat", goal_hat)
        if workspace_origin is None:
            workspace_origin = self.observer.workspace_origin(self.goal_hat)
            if workspace_origin is None:
                raise ValueError(f"workspace_origin: required for task {self.task_name!r} (its observer places "
                                 "no workspace from the goal estimate)")
        origin = _vec("workspace_origin", workspace_origin)
        ws = ref["workspace"]
        low, high = _box("reference.workspace.low", ws["low"]), _box("reference.workspace.high", ws["high"])
        if not np.all(low < high):
            raise ValueError(f"{SPEC_FILE} reference.workspace: low {low.tolist()} must be < high {high.tolist()}")
        # The policy's trained bounds are read (and must be finite) even where they do not apply:
        # a NaN there is a damaged file, never "no bound".
        v_pol, l_pol = _bound("reference.v_max", ref["v_max"]), _bound("reference.l_max", ref["l_max"])
        self.limits = effective_limits(self.safety, v_pol if "v_max" in applies else math.inf,
                                       l_pol if "l_max" in applies else math.inf, origin + low, origin + high)
        tm = spec["timing"]
        self.period = _robot_period(command_period, _bound("timing.command_period_s", tm["command_period_s"]))
        self.decision_period = _bound("timing.decision_period_s", tm["decision_period_s"])
        ratio = self.decision_period / self.period
        self._decision_every = int(round(ratio)) if abs(ratio - round(ratio)) < 1e-9 and round(ratio) >= 1 else None
        self.exact_timing = (self._decision_every is not None
                             and abs(_bound("timing.reference_period_s", tm["reference_period_s"]) - self.period) < 1e-12)
        # The reference always enforces the effective bounds: the owner's v_max and l_max hold even
        # for an interface trained without them (they are then wide enough not to bind in the
        # simulated cell, parl.deploy.safety.simulation_cell).
        self.reference = BoundedReference(self.limits.v_max, self.limits.l_max, self.limits.ws_low,
                                          self.limits.ws_high, self.period)
        c = spec["controller"]
        K = [_bound(f"controller.stiffness[{i}]", k) for i, k in enumerate(c["stiffness"])]
        # the goal the laws and the observation use at each tick: goal_hat, moved by the task's
        # observer where its target follows the robot state (StateObserver.target), in place
        self.goal = self.goal_hat.copy()
        self._ctx = LawContext(self.goal, TranslationalGains(K, _bound("controller.damping_ratio", c["damping_ratio"]),
                                                                 _bound("controller.effective_mass", c["effective_mass"])))
        bad = self.limits.violations(self.goal_hat, np.zeros(3), self.goal_hat,
                                     self._ctx.gains.K, self._ctx.gains.D)
        bad = [b for b in bad if b.startswith(("stiffness", "damping"))]
        if bad:
            raise ValueError(f"{SPEC_FILE} controller: nominal gains beyond the cell's bounds: {'; '.join(bad)}")
        # K and D are commanded only by an interface whose law sets them; the robot keeps its own otherwise.
        self._commands_gains = self.interface.variable_impedance
        if it.get("variable_impedance", self._commands_gains) != self._commands_gains:
            raise ValueError(f"{SPEC_FILE}: interface.variable_impedance={it['variable_impedance']} but interface "
                             f"{it['name']!r} declares {self._commands_gains}")

    @property
    def nominal_gains(self) -> tuple[np.ndarray, np.ndarray]:
        """(K, D) the policy was trained with (policy.json controller): what a robot holds when
        `tick` returns no gains."""
        g = TranslationalGains(self.spec["controller"]["stiffness"], self.spec["controller"]["damping_ratio"],
                               self.spec["controller"]["effective_mass"])
        return g.K.copy(), g.D.copy()

    def use_sensor_axes(self, robot_axes) -> None:
        """The robot's F/T sensor axes (see the class docstring; None: mounted as in training)."""
        self.wrench_frame = WrenchFrame(self.sensor_axes, robot_axes)

    # -- episode ------------------------------------------------------------------------------
    def reset(self) -> None:
        """Start a new episode on the next tick (the reference restarts at that tick's tip), with
        the same goal_hat and workspace; for a new goal estimate build a new PolicyRuntime."""
        self.ticks = 0
        self.decisions = 0
        self._started = False
        self._next_decision_t = 0.0
        self._last_state: RobotState | None = None
        self._x_prev: np.ndarray | None = None           # the last commanded x_d (start: the reference's)
        self.last_observation: np.ndarray | None = None
        self.last_action: np.ndarray | None = None       # normalized, as the policy returned it

    def _start(self, s: RobotState, equilibrium=None) -> None:
        if not self.limits.contains(s.tip_pos):
            raise SafetyStop(f"tip {np.round(s.tip_pos, 4).tolist()} m is outside the workspace "
                             f"[{self.limits.ws_low.tolist()}, {self.limits.ws_high.tolist()}]; not starting")
        self.goal[:] = self.observer.start(self.goal_hat)
        self.interface.reset(self._ctx)
        if equilibrium is None:
            self._x_prev = self.reference.reset(s.tip_pos, s.tip_pos)
        else:
            # The reference starts where the robot holds its equilibrium (a held arm's tip sags
            # off it), and the first command's displacement is measured from there.
            x_e = np.array(equilibrium, dtype=np.float64)
            if x_e.shape != (3,) or not np.all(np.isfinite(x_e)):
                raise SafetyStop(f"implausible state: the robot's equilibrium {equilibrium!r}; allowed: 3 finite numbers (m)")
            self.reference.reset(x_e, s.tip_pos)
            self._x_prev = x_e
        self._started = True

    def check_state(self, state: RobotState) -> RobotState:
        """The state, validated; SafetyStop (one line, naming the field and value) for a non-finite
        or malformed state, one beyond the plausibility bounds (parl.deploy.safety.implausible:
        wrench, tip speed, joint states), a timestamp that does not advance, advances by less than
        half the robot's period (a slow clock) or by more than command_timeout (a late state), or a
        tip that moved more than max_tip_jump since the previous state."""
        try:
            s = state.validated()
        except ValueError as e:
            raise SafetyStop(f"implausible state: {e}") from None
        bad = implausible(s, self.safety)
        if bad:
            raise SafetyStop(f"implausible state: {bad}; nothing commanded")
        prev = self._last_state
        if prev is not None:
            dt = s.time - prev.time
            if not dt > 0:
                raise SafetyStop(f"stale state: time {s.time:.6f} s does not advance past {prev.time:.6f} s")
            if dt < MIN_CLOCK_ADVANCE * self.period:
                raise SafetyStop(f"implausible state: RobotState.time advanced {dt * 1e3:.6g} ms in one tick < "
                                 f"{MIN_CLOCK_ADVANCE:g} x the robot's {self.period * 1e3:g} ms period (a slow or wrong clock)")
            if dt > self.safety.command_timeout:
                raise SafetyStop(f"late state: {dt * 1e3:.1f} ms since the previous one > command_timeout "
                                 f"{self.safety.command_timeout * 1e3:.1f} ms")
            jump = float(np.linalg.norm(s.tip_pos - prev.tip_pos))
            if jump > self.safety.max_tip_jump:
                raise SafetyStop(f"implausible state: the tip jumped {jump * 1e3:.1f} mm in {dt * 1e3:.1f} ms "
                                 f"> max_tip_jump {self.safety.max_tip_jump * 1e3:.1f} mm")
        return s

    # -- the policy's input -------------------------------------------------------------------
    def observation(self, state: RobotState) -> np.ndarray:
        """The flat float32 observation the policy was trained on, for this state and the
        physical action now applied: the task's robot-state entries as the training env writes
        them (the task's StateObserver.write, the env's builder too), then the interface's own,
        in policy.json's key order (InterfaceTransform's concatenation)."""
        s = state
        buf = np.empty(self._state_dim, dtype=np.float32)
        self.observer.write(buf, self.goal, s.tip_pos, s.tip_vel, self.wrench_frame.apply(s.wrench), self._scale,
                            self._v_scale)
        ends = np.cumsum([e.dim for e in self._state])
        parts = {e.key: buf[end - e.dim:end] for e, end in zip(self._state, ends)}
        parts["last_action"] = np.asarray(self.interface.action, dtype=np.float32)
        out = self.interface.flat_observation(parts)
        if out.shape != (self.obs_dim,):
            raise RuntimeError(f"observation has {out.shape[0]} entries, {SPEC_FILE} says {self.obs_dim}")
        return out

    def act(self, observation: np.ndarray) -> np.ndarray:
        """The policy's deterministic normalized action for one observation."""
        with torch.no_grad():   # the network takes a batch: (1, D) -> (1, A)
            a = self.policy(torch.from_numpy(np.ascontiguousarray(observation, dtype=np.float32))[None])[0]
        a = a.numpy().astype(np.float64)
        if a.shape != (self.interface.action_dim,) or not np.all(np.isfinite(a)):
            raise SafetyStop(f"policy returned {a.tolist()}: not {self.interface.action_dim} finite values; "
                             "nothing commanded")
        return a

    # -- the 100 Hz tick ----------------------------------------------------------------------
    def _decision_due(self) -> bool:
        if self._decision_every is not None:
            return self.ticks % self._decision_every == 0
        if self.ticks * self.period + 1e-9 >= self._next_decision_t:
            self._next_decision_t += self.decision_period
            return True
        return False

    def tick(self, state: RobotState, equilibrium=None):
        """One command period: returns (x_d (3,) m, xdot_d (3,) m/s, K (3,) N/m | None, D (3,) N s/m | None);
        SafetyStop instead of a command that breaks `limits` or for an implausible state.
        `equilibrium` (first tick of an episode only): the robot's equilibrium now, task frame,
        where the reference starts (default: the tip)."""
        s = self.check_state(state)
        if not self._started:
            self._start(s, equilibrium)
        self._last_state = s
        # a moving target: as the kernel moved it in training, from the wrench in the training axes
        moved = self.observer.target(s.tip_pos, self.wrench_frame.apply(s.wrench))
        if moved is not None:
            self.goal[:] = moved
        if self._decision_due():
            obs = self.observation(s)
            a = self.act(obs)
            self.interface.begin_decision(self.interface.decode(a), self._ctx)
            self.last_observation, self.last_action = obs, a
            self.decisions += 1
        v_des = self.interface.desired_velocity(s.tip_pos, s.tip_vel, self._ctx)
        x_d, xdot_d = self.reference.step(v_des, s.tip_pos)
        K, D = (self._ctx.gains.K.copy(), self._ctx.gains.D.copy()) if self._commands_gains else (None, None)
        bad = self.limits.violations(x_d, xdot_d, s.tip_pos, K, D, x_prev=self._x_prev, period=self.period)
        if bad:
            raise SafetyStop(f"tick {self.ticks}: unsafe command not sent: {'; '.join(bad)}")
        self._x_prev = x_d.copy()
        self.ticks += 1
        return x_d, xdot_d, K, D


LOG_KEYS = ("time", "tip_pos", "tip_vel", "wrench", "x_d", "xdot_d")


def one_line(text) -> str:
    return " ".join(str(text).split())


def hold_robot(robot) -> str:
    """Hold the robot where it has `hold` (the contract's stop); '' or the hold's own failure as
    ' (hold failed: ...)', to append to the stop's reason (the stop stands either way)."""
    hold = getattr(robot, "hold", None)
    if not callable(hold):
        return ""
    try:
        hold()
    except Exception as e:   # noqa: BLE001 - reported, the stop stands
        return f" (hold failed: {type(e).__name__}: {one_line(e)})"
    return ""


def write_trajectory(path, log: dict, reason: str = "") -> Path:
    """The episode log (run_robot_episode) as an .npz, with the stop reason ("" if none)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, stop_reason=np.array(reason), **{k: np.asarray(v) for k, v in log.items()})
    return path


def check_robot(robot, runtime: PolicyRuntime) -> None:
    """ValueError (one line) for a robot the runtime cannot drive: one integrating the target by
    another rule than the policy's, or one whose control period (`command_period`; a robot that
    declares none follows the contract's COMMAND_PERIOD) is not the runtime's."""
    mode = getattr(robot, "integration", None)
    if mode is not None and mode != runtime.integration:
        raise ValueError(f"robot integrates the target per {mode!r}, the policy was trained with "
                         f"{runtime.integration!r} (policy.json reference.integration)")
    period = getattr(robot, "command_period", COMMAND_PERIOD)
    if abs(period - runtime.period) > 1e-9:
        raise ValueError(f"robot's control period {period!r} s differs from the runtime's {runtime.period!r} s: "
                         "build the PolicyRuntime with command_period=robot.command_period")


def run_robot_episode(robot, runtime: PolicyRuntime, max_ticks: int, done=None, trajectory_path=None) -> dict:
    """Drive `robot` with `runtime` for up to max_ticks command periods (or until `done()`).

    Every command has been checked by `runtime.tick` (SafetyStop instead of a bad one). On any
    stop -- SafetyStop from the runtime, or an exception of the robot (a reflex, a lost
    connection, a missed state) -- nothing more is commanded, `robot.hold()` is called where the
    robot has it (the contract's stop: hold the current pose), the log so far is written to
    `trajectory_path` (if given), and SafetyStop(one-line reason) is raised with `.log`.
    Returns the log: time, tip_pos, tip_vel, wrench, x_d, xdot_d per tick (also written to
    `trajectory_path`).
    """
    check_robot(robot, runtime)
    runtime.use_sensor_axes(getattr(robot, "sensor_axes", None))
    log = {k: [] for k in LOG_KEYS}

    def as_arrays():
        return {k: np.asarray(v, dtype=float) for k, v in log.items()}

    try:
        for _ in range(int(max_ticks)):
            if done is not None and done():
                break
            s = robot.read_state()
            x_d, xdot_d, K, D = runtime.tick(s, getattr(robot, "equilibrium", None))
            log["time"].append(float(s.time))
            log["tip_pos"].append(np.asarray(s.tip_pos, dtype=float))
            log["tip_vel"].append(np.asarray(s.tip_vel, dtype=float))
            log["wrench"].append(np.asarray(s.wrench, dtype=float))
            log["x_d"].append(x_d)
            log["xdot_d"].append(xdot_d)
            robot.command(x_d, xdot_d, K, D)
    except Exception as e:   # noqa: BLE001 - any failure stops the robot the same way
        reason = e.reason if isinstance(e, SafetyStop) else f"robot fault: {type(e).__name__}: {e}"
        reason = one_line(reason) + hold_robot(robot)
        out = as_arrays()
        if trajectory_path is not None:
            write_trajectory(trajectory_path, out, reason)
        raise SafetyStop(reason, out) from e
    out = as_arrays()
    if trajectory_path is not None:
        write_trajectory(trajectory_path, out)
    return out
