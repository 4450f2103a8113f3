"""The control-side loop: an exported policy (parl.export) driving a robot at 100 Hz.

    runtime = PolicyRuntime("outputs/runs/<run>/export_best", goal_hat=estimate, workspace_origin=hole_top)
    while not finished:
        x_d, xdot_d, K, D = runtime.tick(robot.read_state())
        robot.command(x_d, xdot_d, K, D)

Each `tick(state)`:
  1. at the interface's decision rate (every 2 s for APF, 16 ms for the baselines), builds the
     observation exactly as the training env does (policy.json "observation": goal_rel, wrench,
     tcp_vel and the interface's own entries derived from the physical action now applied),
     queries the exported policy (torch.export) for the deterministic normalized action and decodes it with
     the interface's numpy `decode` (`begin_decision`);
  2. evaluates the interface's numpy reference law at the measured tip
     (`desired_velocity`: the APF field g_v F_APF(p), or the commanded velocity) with the
     LawContext the training env gives it too (parl.interfaces.context): the goal estimate and
     the translational gains, built here from the hole estimate and policy.json "controller";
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

Timing. The reference runs at the command period (10 ms), which is APF's reference period, so
for APF (decisions every 200 ticks) the runtime reproduces the training env's schedule exactly
(with integration "tick": exactly while no bound is active inside a period -- the runtime applies
the lead bound and X at the command instants, the training env at every tick).
The baselines were trained with one reference update per 16 ms decision: at a 10 ms command
period their decisions are taken on the first tick at or after each multiple of 16 ms (10 or 20 ms
apart, 62.5 Hz on average) and the reference integrates at 10 ms; `exact_timing` tells which case
applies. A robot that accepts commands every 16 ms can pass `command_period=0.016` to get the
training schedule.

Imports: numpy, torch (only to run the exported program: torch.export.load), json, parl.control and the numpy
half of parl.interfaces; no TorchRL, Hydra or MuJoCo.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import torch

from parl.control.gains import TranslationalGains
from parl.control.reference import BoundedReference
from parl.deploy.robot import COMMAND_PERIOD, RobotState, SafetyLimits
from parl.interfaces import LawContext, get_interface
from parl.interfaces.base import check_reference_bounds
from parl.tasks.peg_in_hole import ObsScale, state_observation

POLICY_FILE = "policy.pt2"
SPEC_FILE = "policy.json"
# /2: the policy is a torch.export program (policy.pt2); /1 artifacts held TorchScript (policy.pt).
SPEC_FORMAT = "parl-policy/2"


def load_spec(artifact_dir) -> dict:
    path = Path(artifact_dir) / SPEC_FILE
    if not path.is_file():
        raise FileNotFoundError(f"{path}: not found (write it with python -m parl.export <run dir>)")
    spec = json.loads(path.read_text())
    if spec.get("format") != SPEC_FORMAT:
        raise ValueError(f"{path}: format {spec.get('format')!r}; this runtime reads {SPEC_FORMAT!r} "
                         "(re-export the run: python -m parl.export <run dir>)")
    return spec


def load_policy(artifact_dir):
    """The exported policy as a callable module: observation (B, D) float32 -> action (B, A)."""
    return torch.export.load(str(Path(artifact_dir) / POLICY_FILE)).module()


def _vec(name: str, v, n: int = 3) -> np.ndarray:
    a = np.array(v, dtype=np.float64)
    if a.shape != (n,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: {np.asarray(v).tolist()}; allowed: {n} finite values")
    return a


class PolicyRuntime:
    """Exported policy + interface law + bounded reference, ticked at the command rate.

    artifact_dir      a directory written by parl.export (policy.pt2, policy.json).
    goal_hat          (3,) m, task frame: the estimated insertion goal (the hole top's centre,
                      policy.json reference.goal_depth below it), fixed for the episode.
    workspace_origin  (3,) m, task frame: the nominal hole top the workspace box is placed around
                      (policy.json reference.workspace is relative to it). Default: the estimated
                      hole top, goal_hat + goal_depth z.
    command_period    s, the tick period (default policy.json timing.command_period_s, 10 ms).
    """

    def __init__(self, artifact_dir, goal_hat, workspace_origin=None, command_period: float | None = None):
        self.artifact_dir = Path(artifact_dir)
        self.spec = spec = load_spec(self.artifact_dir)
        self.policy = load_policy(self.artifact_dir)
        it = spec["interface"]
        self.interface = get_interface(it["name"], **it["kwargs"])
        obs = spec["observation"]
        self.obs_keys = [e["key"] for e in obs["keys"]]
        if tuple(self.obs_keys) != tuple(self.interface.obs_keys):
            raise ValueError(f"{SPEC_FILE}: observation keys {self.obs_keys} differ from interface "
                             f"{it['name']!r}'s {list(self.interface.obs_keys)}")
        if self.interface.action_dim != spec["policy"]["output_dim"]:
            raise ValueError(f"{SPEC_FILE}: policy output {spec['policy']['output_dim']} != action dim "
                             f"{self.interface.action_dim}")
        self.obs_dims = {e["key"]: int(e["dim"]) for e in obs["keys"]}
        self.obs_dim = int(obs["dim"])
        sc = obs["scales"]
        self._scale = ObsScale(float(sc["length"]), float(sc["force"]), float(sc["torque"]))
        self._v_scale = float(sc["v_max"])

        ref = spec["reference"]
        # Which bounds the interface's reference obeys; artifacts from before protocol v2 had both.
        applies = tuple(ref.get("applies", ("v_max", "l_max")))
        self.interface.reference_bounds = check_reference_bounds(list(applies))
        self.integration = ref.get("integration", "update")
        if self.integration not in ("tick", "update"):
            raise ValueError(f"{SPEC_FILE}: reference.integration={self.integration!r}; allowed: tick, update")
        self.goal_hat = _vec("goal_hat", goal_hat)
        if workspace_origin is None:
            workspace_origin = self.goal_hat + np.array([0.0, 0.0, float(ref["goal_depth"])])
        origin = _vec("workspace_origin", workspace_origin)
        ws = ref["workspace"]
        self.limits = SafetyLimits(float(ref["v_max"]) if "v_max" in applies else math.inf,
                                   float(ref["l_max"]) if "l_max" in applies else math.inf,
                                   origin + np.asarray(ws["low"], float), origin + np.asarray(ws["high"], float))
        tm = spec["timing"]
        self.period = float(command_period if command_period is not None else tm.get("command_period_s", COMMAND_PERIOD))
        if not (math.isfinite(self.period) and self.period > 0):
            raise ValueError(f"command_period={command_period}: must be > 0 s")
        self.decision_period = float(tm["decision_period_s"])
        ratio = self.decision_period / self.period
        self._decision_every = int(round(ratio)) if abs(ratio - round(ratio)) < 1e-9 and round(ratio) >= 1 else None
        self.exact_timing = (self._decision_every is not None
                             and abs(float(tm["reference_period_s"]) - self.period) < 1e-12)
        self.reference = BoundedReference(*(v if math.isfinite(v) else None for v in (self.limits.v_max, self.limits.l_max)),
                                          self.limits.ws_low, self.limits.ws_high, self.period)
        c = spec["controller"]
        self._ctx = LawContext(self.goal_hat, TranslationalGains([float(k) for k in c["stiffness"]],
                                                                 float(c["damping_ratio"]), float(c["effective_mass"])))
        # K and D are commanded only by an interface whose law sets them; the robot keeps its own otherwise.
        self._commands_gains = self.interface.variable_impedance
        if it.get("variable_impedance", self._commands_gains) != self._commands_gains:
            raise ValueError(f"{SPEC_FILE}: interface.variable_impedance={it['variable_impedance']} but interface "
                             f"{it['name']!r} declares {self._commands_gains}")
        self.reset()

    # -- episode ------------------------------------------------------------------------------
    def reset(self) -> None:
        """Start a new episode on the next tick (the reference restarts at that tick's tip), with
        the same goal_hat and workspace; for a new hole estimate build a new PolicyRuntime."""
        self.ticks = 0
        self.decisions = 0
        self._started = False
        self._next_decision_t = 0.0
        self.last_observation: np.ndarray | None = None
        self.last_action: np.ndarray | None = None       # normalized, as the policy returned it

    def _start(self, s: RobotState) -> None:
        if not self.limits.contains(s.tip_pos):
            raise ValueError(f"tip {s.tip_pos.tolist()} m is outside the workspace "
                             f"[{self.limits.ws_low.tolist()}, {self.limits.ws_high.tolist()}]; not starting")
        self.interface.reset(self._ctx)
        self.reference.reset(s.tip_pos, s.tip_pos)
        self._started = True

    # -- the policy's input -------------------------------------------------------------------
    def observation(self, state: RobotState) -> np.ndarray:
        """The flat float32 observation the policy was trained on, for this state and the
        physical action now applied: the task's robot-state entries as the training env writes
        them (parl.tasks.peg_in_hole.write_state_observation), then the interface's own, in
        policy.json's key order (InterfaceTransform's concatenation)."""
        s = state
        last = np.asarray(self.interface.action, dtype=np.float32)
        parts = state_observation(self.goal_hat - s.tip_pos, s.wrench, s.tip_vel, self._scale, self._v_scale)
        parts["last_action"] = last
        out = self.interface.flat_observation(parts)
        if out.shape != (self.obs_dim,):
            raise RuntimeError(f"observation has {out.shape[0]} entries, {SPEC_FILE} says {self.obs_dim}")
        return out

    def act(self, observation: np.ndarray) -> np.ndarray:
        """The policy's deterministic normalized action for one observation."""
        with torch.no_grad():   # the program takes a batch: (1, D) -> (1, A)
            a = self.policy(torch.from_numpy(np.ascontiguousarray(observation, dtype=np.float32))[None])[0]
        a = a.numpy().astype(np.float64)
        if a.shape != (self.interface.action_dim,) or not np.all(np.isfinite(a)):
            raise RuntimeError(f"policy returned {a.tolist()}: not {self.interface.action_dim} finite values; "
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

    def tick(self, state: RobotState):
        """One command period: returns (x_d (3,) m, xdot_d (3,) m/s, K (3,) N/m | None, D (3,) N s/m | None)."""
        s = state.validated()
        if not self._started:
            self._start(s)
        if self._decision_due():
            obs = self.observation(s)
            a = self.act(obs)
            self.interface.begin_decision(self.interface.decode(a), self._ctx)
            self.last_observation, self.last_action = obs, a
            self.decisions += 1
        v_des = self.interface.desired_velocity(s.tip_pos, s.tip_vel, self._ctx)
        x_d, xdot_d = self.reference.step(v_des, s.tip_pos)
        self.ticks += 1
        if not self._commands_gains:
            return x_d, xdot_d, None, None
        return x_d, xdot_d, self._ctx.gains.K.copy(), self._ctx.gains.D.copy()


def run_robot_episode(robot, runtime: PolicyRuntime, max_ticks: int, done=None, check: bool = True) -> dict:
    """Drive `robot` with `runtime` for up to max_ticks command periods (or until `done()`).

    With `check`, every command is checked against `runtime.limits` before it is sent and a
    violation raises (nothing is sent). Returns the log: time, tip_pos, tip_vel, x_d, xdot_d per tick.
    """
    mode = getattr(robot, "integration", None)
    if mode is not None and mode != runtime.integration:
        raise ValueError(f"robot integrates the target per {mode!r}, the policy was trained with "
                         f"{runtime.integration!r} (policy.json reference.integration)")
    log = {k: [] for k in ("time", "tip_pos", "tip_vel", "x_d", "xdot_d")}
    for _ in range(int(max_ticks)):
        if done is not None and done():
            break
        s = robot.read_state()
        x_d, xdot_d, K, D = runtime.tick(s)
        if check:
            bad = runtime.limits.violations(x_d, xdot_d, s.tip_pos)
            if bad:
                raise RuntimeError(f"tick {runtime.ticks}: unsafe command not sent: {'; '.join(bad)}")
        log["time"].append(s.time)
        log["tip_pos"].append(np.asarray(s.tip_pos, dtype=float))
        log["tip_vel"].append(np.asarray(s.tip_vel, dtype=float))
        log["x_d"].append(x_d)
        log["xdot_d"].append(xdot_d)
        robot.command(x_d, xdot_d, K, D)
    return {k: np.asarray(v) for k, v in log.items()}
