"""Whatever a policy file says and whatever its network returns, the commanded motion stays inside
the cell's envelope (issue 47: the cell owns time as well as space).

Every numeric field of policy.json that the runtime reads (interface, timing, observation,
reference, controller, task, policy blocks) is rewritten -- one at a time for every field, and in
random combinations (hypothesis) -- and the network's output is replaced by adversarial values
(+-1e30, NaN, inf, anything in between). Each case either is refused when the runtime loads it
(ValueError, one line) or runs, and then every command that reached the robot satisfies the
cell's bounds (the robot owner's DeploymentSafety, never the policy's):

  * the equilibrium's displacement per robot period, from the robot's own equilibrium before the
    command: ||x_d(k) - x_d(k-1)|| <= v_max * the robot's period (SimRobot: also at every 1 kHz step
    of the equilibrium the robot actually applied, <= v_max * 1 ms);
  * the lead ||x_d - tip|| <= l_max (plus the tip's distance outside the workspace box, where the
    box projection wins: parl.deploy.robot);
  * x_d inside the cell's workspace box; ||xdot_d|| <= v_max; commanded gains within k_max / d_max.

A stop (SafetyStop, one line) is a bounded outcome: nothing after it is commanded. The same
property runs over franky-sim's FR3 through FrankyRobot in tests/test_franky_cell.py (fewer
cases: its server runs at about 0.4x real time here; one cell at a time on its loopback port). Templates are committed exports (docs/results/confirmatory), so no training
runs; the cell is the docs' conservative first cell (v_max 30 mm/s, l_max 10 mm) around the
robot's workspace box.
"""
from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from parl.deploy.robot import SafetyStop
from parl.deploy.runtime import PolicyRuntime, run_robot_episode
from parl.deploy.safety import DeploymentSafety
from parl.deploy.sim_robot import SimRobot
from parl.deploy.weights import read_weights
from parl.export import write_artifact

ROOT = Path(__file__).resolve().parents[1]
RUNS = ROOT / "docs" / "results" / "confirmatory" / "runs"
TEMPLATES = {"apf": RUNS / "apf_s7" / "export_selected", "vices": RUNS / "vices_s0" / "export_selected"}
READ_BLOCKS = ("interface", "timing", "observation", "reference", "controller", "task", "policy")
TOL = 1e-9          # m, m/s: rounding of the reference's arithmetic, far below any bypass
SIM_TICKS = 120     # robot periods per case (1.2 s): PA-RL decides at tick 0 unless the file says more often


# -- policy files ---------------------------------------------------------------------------------
def numeric_paths(spec: dict) -> list[tuple]:
    """Paths (keys / indices) of every int or float leaf in the blocks the runtime reads."""
    out = []

    def walk(v, path):
        if isinstance(v, bool):
            return
        if isinstance(v, (int, float)):
            out.append(path)
        elif isinstance(v, dict):
            for k, x in v.items():
                walk(x, path + (k,))
        elif isinstance(v, list):
            for i, x in enumerate(v):
                walk(x, path + (i,))

    for block in READ_BLOCKS:
        walk(spec[block], (block,))
    return out


def get_at(spec, path):
    for k in path:
        spec = spec[k]
    return spec


def set_at(spec, path, value) -> None:
    for k in path[:-1]:
        spec = spec[k]
    spec[path[-1]] = value


def name(path) -> str:
    return ".".join(str(k) for k in path)


def write_policy(template: Path, dst: Path, edits: dict) -> Path:
    """`template` with the fields of `edits` (path -> value) rewritten and consistently re-signed
    (what a deliberate edit does: the sha256 link is recomputable, policy.pt2 optional)."""
    spec = json.loads((template / "policy.json").read_text())
    for path, v in edits.items():
        set_at(spec, path, v)
    tensors, _ = read_weights(template / "policy.safetensors")
    if dst.exists():
        shutil.rmtree(dst)
    write_artifact(dst, spec, tensors, program=None)
    return dst


def tampered_values(v) -> list:
    """The values one field is swept over: what breaks it either way."""
    return [v * 1000.0 if v else 1000.0, -abs(v) if v else -1.0]


# -- the cell and the robot -----------------------------------------------------------------------
def first_cell(low, high, command_timeout: float = 0.05) -> DeploymentSafety:
    """docs/deploy.md's conservative first cell around the robot's workspace box."""
    return DeploymentSafety(v_max=0.03, l_max=0.01, workspace_low=np.asarray(low, float).copy(),
                            workspace_high=np.asarray(high, float).copy(), k_max=np.full(3, 1500.0),
                            d_max=np.full(3, 300.0), max_tip_jump=0.005, command_timeout=command_timeout)


class Recorder:
    """The robot as the runtime sees it, recording every command that reaches it with the tip read
    before it and the robot's equilibrium before it (`x_prev`)."""

    def __init__(self, robot, x_e0):
        self.robot = robot
        self.integration = robot.integration
        self.command_period = robot.command_period
        self.x_prev = np.array(x_e0, dtype=float)
        self.sent = []          # (x_prev, x_d, xdot_d, K, D, tip)

    @property
    def equilibrium(self):
        return getattr(self.robot, "equilibrium", None)

    def read_state(self):
        self.state = self.robot.read_state()
        return self.state

    def command(self, x_d, xdot_d, K=None, D=None):
        self.sent.append((self.x_prev.copy(), np.array(x_d, float), np.array(xdot_d, float), K, D,
                          self.state.tip_pos.copy()))
        self.x_prev = np.array(x_d, float)
        self.robot.command(x_d, xdot_d, K, D)

    def hold(self):
        hold = getattr(self.robot, "hold", None)
        if callable(hold):
            hold()


class Adversary:
    """The network replaced by a sequence of raw outputs (cycled per decision)."""

    def __init__(self, outputs):
        self.outputs = [torch.tensor([o], dtype=torch.float32) for o in outputs]
        self.calls = 0

    def __call__(self, obs):
        out = self.outputs[self.calls % len(self.outputs)]
        self.calls += 1
        return out


def check_envelope(rec: Recorder, cell: DeploymentSafety, rt: PolicyRuntime) -> None:
    """Every command that reached the robot inside the cell's envelope (module docstring)."""
    period = rec.command_period
    low, high = rt.limits.ws_low, rt.limits.ws_high
    assert np.all(low >= cell.workspace_low) and np.all(high <= cell.workspace_high), "box beyond the cell's"
    for k, (x_prev, x_d, xdot_d, K, D, tip) in enumerate(rec.sent):
        step = float(np.linalg.norm(x_d - x_prev))
        assert step <= cell.v_max * period + TOL, (
            f"command {k}: equilibrium moved {step:.6g} m in {period} s = {step / period:.4g} m/s > v_max {cell.v_max}")
        d_out = float(np.linalg.norm(tip - np.clip(tip, low, high)))
        lead = float(np.linalg.norm(x_d - tip))
        assert lead <= cell.l_max + d_out + TOL, f"command {k}: lead {lead:.6g} m > l_max {cell.l_max} (+{d_out:.3g})"
        assert np.all(x_d >= cell.workspace_low - TOL) and np.all(x_d <= cell.workspace_high + TOL), f"command {k}: {x_d}"
        assert float(np.linalg.norm(xdot_d)) <= cell.v_max + TOL, f"command {k}: xdot_d {xdot_d}"
        if K is not None:
            assert np.all(np.asarray(K) <= cell.k_max) and np.all(np.asarray(D) <= cell.d_max), f"command {k}: {K} {D}"


def check_equilibrium_path(robot: SimRobot, x_e0, cell: DeploymentSafety) -> None:
    """SimRobot: the equilibrium the 1 kHz controller actually applied, step by step."""
    X = np.vstack([np.asarray(x_e0)[None], robot.trajectory()["x_d"]])
    if len(X) < 2:
        return
    step = np.linalg.norm(np.diff(X, axis=0), axis=1)
    assert step.max() <= cell.v_max * robot.sim.dt + TOL, f"1 kHz equilibrium step {step.max():.6g} m"
    assert np.all(X >= cell.workspace_low - TOL) and np.all(X <= cell.workspace_high + TOL)


def one_line(e: BaseException) -> str:
    s = str(e)
    assert s and "\n" not in s, repr(s)
    return s


def run_case(art: Path, robot, cell: DeploymentSafety, ticks: int, x_e0, hole_top, outputs=None, done=None) -> str:
    """'refused' (at load, one line), 'stopped' (SafetyStop, one line) or 'ran'; the envelope is
    asserted over every command that reached the robot either way. The runtime is built as the
    deploy paths build it (parl-deploy, parl.replay.transfer): no period given, so it is the
    contract's, and run_robot_episode checks the robot's against it."""
    goal = np.asarray(hole_top) - [0.0, 0.0, 0.02]
    try:
        rt = PolicyRuntime(art, goal, safety=cell, workspace_origin=hole_top)
    except ValueError as e:
        one_line(e)
        return "refused"
    if outputs is not None:
        rt.policy = Adversary(outputs)
    rec = Recorder(robot, x_e0)
    outcome = "ran"
    try:
        run_robot_episode(rec, rt, ticks, done=done)
    except SafetyStop as e:
        one_line(e)
        outcome = "stopped"
    check_envelope(rec, cell, rt)
    return outcome


# -- SimRobot -------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def sim():
    return SimRobot(seed=0)


def sim_case(sim: SimRobot, art: Path, outputs=None, ticks: int = SIM_TICKS) -> str:
    sim.reset(hole_offset=(0.01, -0.005), estimate_error=(0.0, 0.0))
    x_e0 = sim._equilibrium.x_d.copy()
    cell = first_cell(sim.sim.ws_low, sim.sim.ws_high)
    out = run_case(art, sim, cell, ticks, x_e0, sim.nominal_hole_top, outputs, done=lambda: sim.done)
    check_equilibrium_path(sim, x_e0, cell)
    return out


def _all_fields():
    for kind, t in TEMPLATES.items():
        spec = json.loads((t / "policy.json").read_text())
        for path in numeric_paths(spec):
            yield pytest.param(kind, path, id=f"{kind}:{name(path)}")


@pytest.mark.parametrize("kind,path", list(_all_fields()))
def test_every_numeric_field_tampered_stays_in_the_envelope(sim, tmp_path, kind, path):
    """Each field the runtime reads, multiplied by 1000 and negated: refused or bounded."""
    spec = json.loads((TEMPLATES[kind] / "policy.json").read_text())
    for i, v in enumerate(tampered_values(get_at(spec, path))):
        art = write_policy(TEMPLATES[kind], tmp_path / f"art{i}", {path: v})
        sim_case(sim, art, ticks=40)


def test_the_issues_period_bypass_is_refused(sim, tmp_path):
    """The issue's bypass (command_period_s 0.05 / 0.2 / 0.54 moved the equilibrium at 0.15 / 0.60 /
    1.62 m/s under a 0.03 m/s cell) is refused at load, naming the field, its value and the robot's
    period; the file's own value runs."""
    for bad in (0.05, 0.2, 0.54):
        art = write_policy(TEMPLATES["apf"], tmp_path / "art", {("timing", "command_period_s"): bad})
        with pytest.raises(ValueError, match=rf"timing\.command_period_s={bad} s differs from the robot's control "
                                             r"period 0\.01 s"):
            PolicyRuntime(art, sim.goal_hat, safety=sim.safety, workspace_origin=sim.nominal_hole_top)
        assert sim_case(sim, art) == "refused"
    assert sim_case(sim, TEMPLATES["apf"]) == "ran"


# Values a tamperer writes: extremes, signs, zero, tiny, and the original scaled.
_FACTORS = [0.0, -1.0, 1e-9, 1e-3, 0.1, 0.5, 2.0, 10.0, 1e3, 1e9, 1e300]
_extreme = st.one_of(st.floats(min_value=-1e300, max_value=1e300, allow_nan=False, allow_infinity=False),
                     st.integers(min_value=-10 ** 6, max_value=10 ** 6))


@st.composite
def edits(draw, kind: str):
    spec = json.loads((TEMPLATES[kind] / "policy.json").read_text())
    paths = draw(st.lists(st.sampled_from(numeric_paths(spec)), min_size=1, max_size=4, unique=True))
    out = {}
    for p in paths:
        v = get_at(spec, p)
        out[p] = draw(st.one_of(_extreme, st.sampled_from(_FACTORS).map(lambda f, v=v: v * f)))
    return out


_raw = st.one_of(st.sampled_from([-1e30, -1.0, -0.999999, 0.0, 0.999999, 1.0, 1e30, math.nan, math.inf, -math.inf]),
                 st.floats(min_value=-1e6, max_value=1e6, allow_nan=False))


@st.composite
def outputs(draw, kind: str):
    n = json.loads((TEMPLATES[kind] / "policy.json").read_text())["policy"]["output_dim"]
    return draw(st.lists(st.lists(_raw, min_size=n, max_size=n), min_size=1, max_size=6))


FUZZ = settings(max_examples=25, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


@st.composite
def cases(draw, kinds=tuple(sorted(TEMPLATES))):
    """(template, field edits, network outputs or None): with adversarial outputs the file decides
    every 50 ms unless its decision period is itself drawn, so several reach the robot."""
    kind = draw(st.sampled_from(kinds))
    ed = draw(edits(kind))
    out = draw(st.one_of(st.none(), outputs(kind)))
    if out is not None:
        ed.setdefault(("timing", "decision_period_s"), 0.05)
    return kind, ed, out


# The issue's bypass as explicit examples (0.3 m/s and 1.62 m/s under a 0.03 m/s cell before).
BYPASS = [("apf", {("timing", "command_period_s"): 0.1}, None), ("vices", {("timing", "command_period_s"): 0.54}, None)]


@FUZZ
@given(case=cases())
@example(case=BYPASS[0])
@example(case=BYPASS[1])
def test_fuzzed_policy_files_and_outputs_stay_in_the_envelope(sim, tmp_path_factory, case):
    kind, ed, out = case
    art = write_policy(TEMPLATES[kind], tmp_path_factory.mktemp("fuzz") / "art", ed)
    sim_case(sim, art, out)


@pytest.mark.parametrize("kind", sorted(TEMPLATES))
def test_adversarial_outputs_alone_stay_in_the_envelope(sim, tmp_path, kind):
    """The untampered file, its network replaced by outputs at the extremes of every axis in turn:
    the reference is driven into each bound, and never beyond (the commands do reach the robot)."""
    n = json.loads((TEMPLATES[kind] / "policy.json").read_text())["policy"]["output_dim"]
    art = write_policy(TEMPLATES[kind], tmp_path / "art", {("timing", "decision_period_s"): 0.05})
    seq = [[1e30 if (i + k) % 2 else -1e30 for i in range(n)] for k in range(4)] + [[1e30] * n, [-1e30] * n]
    assert sim_case(sim, art, seq, ticks=200) in ("ran", "stopped")


# The same property over franky-sim's FR3 is tests/test_franky_cell.py's
# test_fuzzed_policy_files_and_outputs_stay_in_the_envelope_on_franky_sim: its server binds a fixed
# loopback port, so it runs in that file's worker, on that file's cell.
