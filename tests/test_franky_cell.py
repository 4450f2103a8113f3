"""The exported policy over the real robot protocol: PolicyRuntime -> FrankyRobot (franky) ->
libfranka's network protocol on loopback -> franky-sim's MuJoCo FR3 with parl's peg and hole
block (parl.deploy.franky_cell).

* A smoke-run PA-RL policy runs whole episodes; every command respects the runtime's bounds
  (the cell owner's, tightened by the policy's); the state stream's rate and latency are
  recorded (printed, and as pytest properties).
* A scripted policy (a constant PA-RL action: the linear attractor at the goal) inserts.
* Faults: the server stops mid-episode, the state stream stalls (a late state), a command would
  break a bound, the robot reports a reflex. Each: nothing more is commanded, the stop is one
  line, the trajectory so far is written, and nothing hangs (every wait is bounded).
"""
from __future__ import annotations

import json
import threading
import time
from pathlib import Path

import mujoco
import numpy as np
import pytest
import torch
from hypothesis import HealthCheck, example, given, settings
from torch import nn

# franky and franky-sim are the [robot] extra, which `make test` installs: no skip if they are missing.
from parl.deploy.franky_cell import FrankySimCell
from parl.deploy.robot import SafetyStop
from parl.deploy.runtime import PolicyRuntime, run_robot_episode
from parl.deploy.safety import SPEED_LIMITS
from parl.export import export, export_program, write_artifact

import test_envelope_fuzz as fuzz  # noqa: E402  (the envelope property's policy files and checks)
from conftest import smoke_run  # noqa: E402

EPISODE_S = 4.0       # robot seconds per episode (two PA-RL decisions)


@pytest.fixture(scope="module")
def smoke_artifact(tmp_path_factory):
    run = smoke_run("apf", tmp_path_factory.getbasetemp() / "smoke_runs")
    return export(run, "best", tmp_path_factory.mktemp("apf_franky"))


def scripted_artifact(src: Path, dst: Path) -> Path:
    """`src` with its network replaced by a constant PA-RL action: the linear attractor (weight
    0.5) at the goal estimate, both Gaussians off (parl.replay.scripted.ScriptedAPF's descent)."""
    from parl.agents.deterministic import DeterministicPolicy, network_description
    from parl.control.apf import APFParams
    from parl.interfaces import get_interface

    spec = json.loads((src / "policy.json").read_text())
    dec = get_interface("apf", **spec["interface"]["kwargs"]).decoder
    n = dec.num_gaussians
    sig = 0.5 * (dec.low[4 * (n + 1):] + dec.high[4 * (n + 1):])
    a = dec.encode(APFParams(offsets=np.zeros((n + 1, 3)), weights=np.r_[0.5, np.zeros(n)], sigmas=sig))
    obs_dim = spec["policy"]["input_dim"]
    lin = nn.Linear(obs_dim, 2 * len(a))
    with torch.no_grad():
        lin.weight.zero_()
        lin.bias.copy_(torch.cat([torch.atanh(torch.as_tensor(np.clip(a, -0.999999, 0.999999), dtype=torch.float32)),
                                  torch.zeros(len(a))]))
    module = DeterministicPolicy(nn.Sequential(lin), len(a), -1.0, 1.0).eval()
    spec["policy"]["network"], tensors = network_description(module)
    write_artifact(dst, spec, tensors, export_program(module, obs_dim))
    return dst


@pytest.fixture(scope="module")
def scripted(smoke_artifact, tmp_path_factory):
    return scripted_artifact(smoke_artifact, tmp_path_factory.mktemp("apf_scripted"))


class Cells:
    """The server binds 127.0.0.1 only, so one cell runs at a time: `shared` for the tests that
    leave it usable, `fresh()` (closing the shared one) for those that break it (they run last)."""

    def __init__(self):
        self._shared = None
        self._fresh = None

    @property
    def shared(self) -> FrankySimCell:
        assert self._fresh is None, "a fresh cell replaced the shared one: destructive tests run last"
        if self._shared is None:
            self._shared = FrankySimCell()
            self._shared.start()
        return self._shared

    def fresh(self, task=None) -> FrankySimCell:
        self.close()
        self._fresh = FrankySimCell(task=task)
        self._fresh.start()
        return self._fresh

    def close(self) -> None:
        for c in (self._shared, self._fresh):
            if c is not None:
                c.close()
        self._shared = None


@pytest.fixture(scope="module")
def cells():
    # The in-process server is a Python thread: a full garbage collection of a long pytest
    # session's heap holds the GIL long enough to stall it past the adapter's watchdog. Freezing
    # the objects that exist now keeps later collections small.
    import gc
    gc.collect()
    gc.freeze()
    c = Cells()
    yield c
    c.close()
    c._fresh = None
    gc.unfreeze()


@pytest.fixture
def cell(cells):
    return cells.shared


def runtime_for(art, c) -> PolicyRuntime:
    spec = json.loads((art / "policy.json").read_text())
    goal = c.nominal_hole_top - np.array([0.0, 0.0, spec["reference"]["goal_depth"]])
    return PolicyRuntime(art, goal, safety=c.safety(), workspace_origin=c.nominal_hole_top)


def start_episode(c, rt, robot=None, **kw):
    """Connect (or reuse) a FrankyRobot, take control, approach the start pose; new episode."""
    if robot is None:
        robot = c.connect(rt.nominal_gains, **kw)
    robot.start()
    robot.move_to(c.start_tip(), speed=0.03)
    rt.reset()
    return robot


def check_bounds(log, limits) -> None:
    assert len(log["time"]) > 0
    speed = np.linalg.norm(log["xdot_d"], axis=1)
    lead = np.linalg.norm(log["x_d"] - log["tip_pos"], axis=1)
    assert speed.max() <= limits.v_max * (1 + 1e-9), speed.max()
    assert lead.max() <= limits.l_max * (1 + 1e-9), lead.max()
    assert np.all(log["x_d"] >= limits.ws_low - 1e-12) and np.all(log["x_d"] <= limits.ws_high + 1e-12)


# -- whole episodes of the smoke policy ---------------------------------------------------------
def test_smoke_policy_episodes_over_the_protocol(cell, smoke_artifact, record_property):
    rt = runtime_for(smoke_artifact, cell)
    robot = cell.connect(rt.nominal_gains)
    ages, n_ticks = [], int(EPISODE_S / rt.period)
    orig = robot.read_state

    def timed_read():
        s = orig()
        age = cell.state_age(s.time)
        if age is not None:
            ages.append(age)
        return s

    robot.read_state = timed_read
    max_gaps = []
    for episode in range(2):
        start_episode(cell, rt, robot)
        w0, steps0 = time.perf_counter(), cell.steps
        log = run_robot_episode(robot, rt, n_ticks)
        wall = time.perf_counter() - w0
        check_bounds(log, rt.limits)
        assert len(log["time"]) == n_ticks and rt.decisions == int(np.ceil(n_ticks / 200))
        gaps = np.diff(log["time"])
        # robot clock: never two commands within one period, and the period is the usual step; a
        # longer gap (the server falling behind on a loaded machine) is recorded, not asserted
        assert gaps.min() >= rt.period - 1e-9 and np.median(gaps) == pytest.approx(rt.period, abs=1e-6)
        max_gaps.append(float(gaps.max()))
        assert np.linalg.norm(log["tip_pos"][-1] - log["tip_pos"][0]) > 1e-3     # the policy moved the peg
        # the cell's F/T site sits on the EE frame: the axes the robot states are the site's, and
        # the runtime re-expresses its wrench in the training sensor's (parl.deploy.sensor_frame)
        site = cell.d.site_xmat[mujoco.mj_name2id(cell.m, mujoco.mjtObj.mjOBJ_SITE, "cell_ft_site")].reshape(3, 3)
        # (the site at the episode's end: the held orientation up to the tool's tilt under contact, < 0.05 rad)
        np.testing.assert_allclose(robot.sensor_axes, site, atol=0.05)
        np.testing.assert_allclose(rt.wrench_frame.matrix, rt.sensor_axes.T @ site, atol=0.05)
        assert np.abs(rt.wrench_frame.matrix - np.eye(3)).max() > 0.9     # a quarter turn about the tool axis
        robot.hold()
    rate = (cell.steps - steps0) / wall
    stream = {"server_states_per_wall_s": rate, "robot_time_per_wall_s": float(log["time"][-1] - log["time"][0]) / wall,
              "state_age_ms_median": 1e3 * float(np.median(ages)), "state_age_ms_p99": 1e3 * float(np.percentile(ages, 99)),
              "command_wait_ms_mean": float(np.mean(robot.stats["command_wait_ms"])),
              "command_gap_ms_max": 1e3 * max(max_gaps)}
    for k, v in stream.items():
        record_property(k, v)
    print("franky-sim state stream:", json.dumps({k: round(v, 3) for k, v in stream.items()}))
    # rates and latencies are measurements of this machine (recorded above), not pass criteria
    assert all(np.isfinite(v) and v >= 0 for v in stream.values()) and rate > 0


@pytest.fixture(scope="module")
def fuzz_tmp(tmp_path_factory):
    return tmp_path_factory.mktemp("franky_fuzz")


FUZZ = settings(max_examples=6, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


@FUZZ
@given(case=fuzz.cases(("apf",)))
@example(case=("apf", {("timing", "command_period_s"): 0.03}, None))   # issue 47's 0.15 m/s under a cell of 0.05
def test_fuzzed_policy_files_and_outputs_stay_in_the_envelope_on_franky_sim(cells, fuzz_tmp, case):
    """tests/test_envelope_fuzz.py's property (every numeric policy.json field and adversarial
    network outputs: refused at load, or every command inside the cell's envelope) over
    franky-sim's FR3 through FrankyRobot, on this file's shared cell."""
    import uuid
    c = cells.shared
    _, ed, out = case
    art = fuzz.write_policy(fuzz.TEMPLATES["apf"], fuzz_tmp / uuid.uuid4().hex / "art", ed)
    own = c.safety()
    safety = fuzz.first_cell(own.workspace_low, own.workspace_high, own.command_timeout)
    top = c.nominal_hole_top
    nominal = PolicyRuntime(fuzz.TEMPLATES["apf"], top - [0.0, 0.0, 0.02], safety=safety, workspace_origin=top).nominal_gains
    robot = c.connect(nominal)
    robot.start()
    try:
        robot.move_to(c.start_tip(), speed=0.03)
        fuzz.run_case(art, robot, safety, 80, robot._x_e.copy(), top, out)
    finally:
        robot.hold()


def test_scripted_policy_inserts(cell, scripted):
    rt = runtime_for(scripted, cell)
    robot = start_episode(cell, rt)
    goal = rt.goal_hat
    held = {"n": 0}
    orig = robot.read_state

    def read():      # counts consecutive states inside parl's success tolerance (3 mm deep, 2.8 mm lateral)
        s = orig()
        ok = abs(s.tip_pos[2] - goal[2]) < 0.003 and np.linalg.norm(s.tip_pos[:2] - goal[:2]) < 0.0028
        held["n"] = held["n"] + 1 if ok else 0
        return s

    robot.read_state = read
    log = run_robot_episode(robot, rt, int(6.0 / rt.period), done=lambda: held["n"] >= 50)   # held 0.5 s
    robot.hold()
    tip = log["tip_pos"]
    inside = (np.abs(tip[:, 2] - goal[2]) < 0.003) & (np.linalg.norm(tip[:, :2] - goal[:2], axis=1) < 0.0028)
    check_bounds(log, rt.limits)
    assert inside[-50:].all(), f"final tip {tip[-1]}, goal {goal}"
    assert np.abs(cell.tip_pos() - goal).max() < 0.003          # the simulator agrees: inserted
    assert log["wrench"][:, 2].max() < 30.0                      # no hard press on the way


def test_parls_law_on_the_fr3_takes_a_policys_gains(cell, scripted):
    """law="parl" with gains per command (what VICES's runtime sends): the torque loop takes each
    new (K, D) at its next tick; the command stream runs without a fault and the tip follows a
    target moved 10 mm along x. (A gain change once reached franky's tracker API, which a torque
    motion does not have: the first VICES command stopped the robot.)"""
    with pytest.raises(ValueError, match=r"gains_time_constant=0: allowed: a finite number > 0"):
        cell.connect(runtime_for(scripted, cell).nominal_gains, gains_time_constant=0)
    rt = runtime_for(scripted, cell)
    robot = start_episode(cell, rt, law="parl")
    x0 = robot.read_state().tip_pos.copy()
    target = x0 + [0.01, 0.0, 0.0]
    for k in range(60):
        K = np.full(3, 900.0 if k % 2 else 1500.0)
        D = 2.0 * np.sqrt(K * 2.0)
        robot.command(target, np.zeros(3), K, D)
    assert np.array_equal(robot._gains[0], K) and np.array_equal(robot._gains[1], D)
    assert robot._law_ticks > 0 and robot._law_error is None
    moved = robot.read_state().tip_pos - x0
    robot.hold()
    assert moved[0] > 0.005 and np.abs(moved[1:]).max() < 0.003, moved


def test_the_cells_limits_for_a_transfer_trial_are_the_simulated_cells(cell):
    """FrankySimCell.safety: the cell's cautious speed and lead by default, parl's simulated
    cell's (the nominal transfer trial's) on request; the box, gains and timing the same."""
    own, sim = cell.safety(), cell.safety("simulation")
    assert (own.v_max, own.l_max) == SPEED_LIMITS["cell"] == (0.05, 0.015)
    assert (sim.v_max, sim.l_max) == SPEED_LIMITS["simulation"]
    same = ("workspace_low", "workspace_high", "k_max", "d_max", "max_tip_jump", "command_timeout")
    assert all(np.array_equal(getattr(own, f), getattr(sim, f)) for f in same)
    with pytest.raises(ValueError, match="limits=.fast.: allowed: simulation, cell"):
        cell.safety("fast")


# -- faults --------------------------------------------------------------------------------------
def _run_with_fault(c, rt, robot, inject, at_s, path, ticks=300):
    timer = threading.Timer(at_s, inject)
    timer.start()
    t0 = time.perf_counter()
    try:
        with pytest.raises(SafetyStop) as e:
            run_robot_episode(robot, rt, ticks, trajectory_path=path)
    finally:
        timer.cancel()
    elapsed = time.perf_counter() - t0
    reason = str(e.value)
    assert "\n" not in reason and reason
    saved = np.load(path)
    assert str(saved["stop_reason"]) == reason
    n = len(e.value.log["time"])
    assert 0 < n < ticks and saved["tip_pos"].shape == (n, 3)
    return reason, elapsed, e.value.log


def test_command_violating_a_bound_is_not_sent(cell, scripted, tmp_path):
    rt = runtime_for(scripted, cell)
    robot = start_episode(cell, rt)
    sent = []
    orig_cmd = robot.command
    robot.command = lambda *a: (sent.append(np.array(a[0])), orig_cmd(*a))[1]
    orig_step = rt.reference.step

    def faulty(v, p):
        x_d, xdot_d = orig_step(v, p)
        return (x_d + [0.0, 0.0, 0.05], xdot_d) if rt.ticks == 50 else (x_d, xdot_d)

    rt.reference.step = faulty
    path = tmp_path / "bound.npz"
    with pytest.raises(SafetyStop, match=r"tick 50: unsafe command not sent: .*\|\|x_d - p\|\|") as e:
        run_robot_episode(robot, rt, 300, trajectory_path=path)
    assert len(sent) == 50 and len(e.value.log["time"]) == 50
    assert all(not rt.limits.violations(x, np.zeros(3), p) for x, p in zip(sent, e.value.log["tip_pos"]))
    assert robot.tracker is None                                  # held: the tracking motion ended
    assert "unsafe command" in str(np.load(path)["stop_reason"])


def test_late_state_stops(cell, scripted, tmp_path):
    """The server's loop stalls for 2.5 s. libfranka's clock (message ids) stalls with it, so
    the adapter's wall-clock watchdog (state_timeout: 1 s in this cell, 50 ms on a real one), or
    libfranka's own UDP timeout when it fires first, is what sees the late state (the runtime's own check covers gaps in the robot clock:
    test_deploy_trust)."""
    rt = runtime_for(scripted, cell)
    robot = start_episode(cell, rt)
    reason, elapsed, log = _run_with_fault(cell, rt, robot, lambda: cell.pause(2.5), 0.8, tmp_path / "late.npz")
    # Two watchdogs of about the same period race here: the adapter's (1 s) and libfranka's own UDP
    # receive timeout; either one stopping the episode on the stalled stream is the property (a
    # fresh clone's make test once saw libfranka's fire first)
    watchdog = "no new robot state for" in reason and "state_timeout 1000 ms" in reason
    assert "robot fault" in reason and (watchdog or "UDP receive: Timeout" in reason), reason
    assert elapsed < 10.0


def test_deploy_cli_dry_run(cells, smoke_artifact, tmp_path, capsys):
    """python -m parl.deploy ... --robot franky --host 127.0.0.1 --dry-run against the cell:
    connects, reads the stream, checks frames and the workspace, commands nothing; a wrong tool
    transform puts the tip outside the workspace and fails the dry run."""
    import gc

    from parl.deploy.__main__ import main as deploy_main
    from parl.deploy.franky_cell import TOOL

    c = cells.fresh()
    safety = tmp_path / "cell.json"
    safety.write_text(json.dumps(c.safety().to_dict()))
    goal = (c.nominal_hole_top - [0.0, 0.0, 0.02]).tolist()
    args = [str(smoke_artifact), "--robot", "franky", "--host", "127.0.0.1", "--safety", str(safety),
            "--goal", *map(str, goal), "--realtime", "ignore", "--dry-run"]
    tip0 = c.tip_pos()
    assert deploy_main(args + ["--tool", *map(str, TOOL)]) == 0
    out = capsys.readouterr().out
    assert "dry run passed; nothing was commanded" in out and "[FAIL]" not in out and out.count("[ok]") == 7
    # K_F_ext_hat_K's axes, franky's EE frame: a quarter turn about the tool axis off the training sensor's
    assert "its wrench is turned -90.0 deg about the tool axis into the policy's axes" in out
    gc.collect()                                    # the CLI's franky.Robot disconnects
    assert deploy_main(args + ["--tool", "0", "0", "-0.135"]) == 1
    out = capsys.readouterr().out
    assert "[FAIL] tip" in out and "inside the workspace" in out
    assert np.linalg.norm(c.tip_pos() - tip0) < 1e-3          # nothing commanded: the arm stayed put
    (tmp_path / "bad.json").write_text(json.dumps({**c.safety().to_dict(), "v_max": None}))
    assert deploy_main([*args[:6], str(tmp_path / "bad.json"), *args[7:], "--tool", *map(str, TOOL)]) == 2
    assert "v_max=None" in capsys.readouterr().err


def test_reflex_stops(cells, scripted, tmp_path):
    c = cells.fresh()
    rt = runtime_for(scripted, c)
    robot = start_episode(c, rt)
    reason, elapsed, _ = _run_with_fault(c, rt, robot, c.reflex, 0.8, tmp_path / "reflex.npz")
    assert "robot fault" in reason and "motion aborted by reflex" in reason and "cartesian_reflex" in reason, reason
    assert elapsed < 10.0


def test_server_stops_mid_episode(cells, scripted, tmp_path):
    c = cells.fresh()
    rt = runtime_for(scripted, c)
    robot = start_episode(c, rt)
    reason, elapsed, _ = _run_with_fault(c, rt, robot, c.stop_server, 0.8, tmp_path / "stop.npz")
    assert "robot fault" in reason and ("no new robot state" in reason or "no longer in control" in reason
                                        or "Network" in reason), reason
    assert elapsed < 10.0


def test_transfer_condition_on_the_fr3(cells, scripted, smoke_artifact, monkeypatch):
    """parl.replay.transfer's franky_fr3 condition: the trial on franky-sim's FR3 over the
    protocol, paired with the SimRobot trial (same start offset and goal-estimate error). The
    scripted PA-RL action succeeds on both robots from the centre start."""
    import dataclasses

    from parl.config import compose, env_kwargs
    from parl.replay.transfer import _job, summarize

    cells.close()                                    # run_franky_trial starts its own cell
    kw = env_kwargs(compose(["action=apf", "experiment=smoke"]))
    task = dataclasses.replace(kw["task"], timeout=5.0, success_hold=0.5)
    limits = []        # the owner's bounds each trial's runtime ran under
    real = PolicyRuntime.__init__

    def recording(self, *a, **k):
        real(self, *a, **k)
        limits.append((self.safety.v_max, self.safety.l_max))

    monkeypatch.setattr(PolicyRuntime, "__init__", recording)
    rows = [_job((str(scripted), task, kw["gains"], c, 0, (0.0, 0.0), 7, False)) for c in ("nominal", "franky_fr3")]
    sim, fr3 = rows
    # the FR3 trial runs under the nominal trial's speed and lead limits: only the robot differs
    assert limits[0] == limits[1] == SPEED_LIMITS["simulation"], limits
    assert fr3["condition"] == "franky_fr3" and fr3["sim_error"] == ""
    assert sim["success"] == 1 and fr3["success"] == 1, rows
    assert fr3["final_distance"] < 0.003 and 0.5 <= fr3["completion_time"] < 5.0
    assert summarize(rows, ["nominal", "franky_fr3"])[1]["success_rate"] == 1.0


def _fake_franky_scene():
    """The parts of a franky-sim MujocoSimulator scene add_peg_and_hole edits (no server)."""
    import types
    import xml.etree.ElementTree as ET

    scene = ET.fromstring("<mujoco><asset/><worldbody><body name='robot0_hand'/></worldbody></mujoco>")
    return types.SimpleNamespace(scene=scene, worldbody=scene.find("worldbody"))


def test_the_cell_builds_the_block_of_the_policys_task():
    """cell_task reads policy.json's task block (fields checked, another task refused); the cell's
    block is the one training builds for that config: the tight clearance's opening, not the paper's."""
    import dataclasses
    import xml.etree.ElementTree as ET

    from parl.config_fields import ConfigError
    from parl.deploy.franky_cell import add_peg_and_hole, cell_task
    from parl.tasks.peg_in_hole.rules import TaskConfig
    from parl.tasks.peg_in_hole.scene import PAPER, scene_xml
    from parl.tasks.peg_in_hole.task import geometry

    paper = {"task": {"name": "peg_in_hole", **dataclasses.asdict(TaskConfig())}}
    assert cell_task(paper) == TaskConfig() and geometry(cell_task(paper)) == PAPER
    tight = {"task": {**paper["task"], "radial_clearance": 0.00025, "chamfer": 0.0005, "hole_depth": 0.023}}
    cfg = cell_task(tight)
    assert (cfg.radial_clearance, cfg.chamfer, cfg.hole_depth) == (0.00025, 0.0005, 0.023)
    with pytest.raises(ValueError, match="franky-sim cell builds peg_in_hole and surface_following only"):
        cell_task({"task": {"name": "some_other_task"}})
    with pytest.raises(ConfigError, match=r"policy\.json task\.radial_clearance=0\.5: allowed range \[5e-05, 0\.005\]"):
        cell_task({"task": {**paper["task"], "radial_clearance": 0.5}})

    def block(root, prefix=""):
        body = next(b for b in root.iter("body") if b.get("name") == ("cell_world" if prefix else "hole"))
        return {g.get("name")[len(prefix):]: (g.get("size"), g.get("pos"), g.get("mesh")) for g in body.iter("geom")}

    for g in (PAPER, geometry(cfg)):
        sim = _fake_franky_scene()
        add_peg_and_hole(sim, np.zeros(3), g)
        assert block(sim.scene, "cell_") == block(ET.fromstring(scene_xml(g)))
        meshes = {m.get("name"): m.get("vertex") for m in sim.scene.find("asset")}
        want = {m.get("name"): m.get("vertex") for m in ET.fromstring(scene_xml(g)).find("asset").iter("mesh")}
        assert meshes == want
    assert block(ET.fromstring(scene_xml(geometry(cfg)))) != block(ET.fromstring(scene_xml(PAPER)))


def test_cell_cli_refuses_a_policy_of_another_task(tmp_path, capsys):
    from parl.deploy.franky_cell import main

    (tmp_path / "policy.json").write_text("{}")
    assert main(["--policy", str(tmp_path), "--seconds", "0"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("parl.deploy.franky_cell: ") and "format" in err and "Traceback" not in err


# -- surface following: its moving target from the robot state, through the same deploy command --
@pytest.fixture(scope="module")
def surface_artifacts(tmp_path_factory):
    """A surface-following smoke export (PA-RL) and its scripted twin: the linear attractor at the
    goal estimate, which the runtime moves along the path as the probe progresses in contact."""
    run = smoke_run("apf", tmp_path_factory.getbasetemp() / "smoke_runs", ["task=surface_following"])
    art = export(run, "best", tmp_path_factory.mktemp("surface_export"))
    return art, scripted_artifact(art, tmp_path_factory.mktemp("surface_scripted"))


@pytest.mark.long
def test_surface_following_runs_on_the_cell_and_its_target_follows_the_path(cells, surface_artifacts, tmp_path):
    """The scripted surface-following policy on franky-sim's FR3 with the plate and probe of its
    policy.json: the probe lands, the runtime's target (computed from the state the protocol
    reports and the cell's F/T, as the kernel does in training) leads it along +x, the probe slides
    most of the path in contact with the normal force in the task's band, and every command keeps
    the bounds."""
    from parl.deploy.franky_cell import cell_task
    from parl.deploy.runtime import load_spec

    _, scripted = surface_artifacts
    task = cell_task(load_spec(scripted))
    c = cells.fresh(task)
    rt = PolicyRuntime(scripted, c.goal, safety=c.safety())     # workspace origin: the observer's estimate
    # the box: the policy's, placed around the plate estimate, inside the cell's
    assert np.all(rt.limits.ws_low >= c.safety().workspace_low) and np.all(rt.limits.ws_high <= c.safety().workspace_high)
    robot = c.connect(rt.nominal_gains)
    robot.start()
    robot.move_to(c.start_tip(), speed=0.03)
    rt.reset()
    log = run_robot_episode(robot, rt, int(8.0 / rt.period), trajectory_path=tmp_path / "surface.npz")
    robot.hold()
    check_bounds(log, rt.limits)
    f_n = log["wrench"][:, 2]
    touched = np.flatnonzero(f_n >= task.contact_force)
    assert touched.size, f_n.max()
    path_start = c.goal + [0.0, 0.0, task.press_depth]
    progress = log["tip_pos"][touched[0]:, 0] - path_start[0]
    assert progress.max() > 0.6 * task.path_length, progress.max()
    # the target moved with the progress, a lookahead ahead, press_depth below the surface
    assert rt.goal[0] - path_start[0] > 0.6 * task.path_length and abs(rt.goal[2] - c.goal[2]) < 1e-12
    band = (f_n[touched[0]:] >= task.force_low) & (f_n[touched[0]:] <= task.force_high)
    assert band.mean() > 0.5, (band.mean(), np.percentile(f_n[touched[0]:], [5, 50, 95]))


@pytest.mark.long
def test_the_transfer_check_runs_a_surface_following_policy(cells, surface_artifacts, tmp_path, tmp_path_factory,
                                                             capsys):
    """parl.replay.transfer on a surface-following policy: the runtime on parl's own simulator and
    on the FR3 cell from the task's grid position (its path offset), on the same episode (the
    plate's offset, height and tilt), each judged by the task's own rule: both report its record
    (path progress, band fractions). The hole's tilt is refused in one line."""
    import csv

    from parl.replay.transfer import main as transfer_main

    cells.close()                                    # the FR3 trial starts its own cell
    run = smoke_run("apf", tmp_path_factory.getbasetemp() / "smoke_runs", ["task=surface_following"])   # the fixture's
    _, scripted = surface_artifacts
    args = [str(run), "--artifact", str(scripted), "--out", str(tmp_path), "--grid", "1", "--workers", "1"]
    assert transfer_main(args + ["--conditions", "nominal,franky_fr3"]) == 0
    with open(tmp_path / "trials.csv") as f:
        sim, fr3 = list(csv.DictReader(f))
    for r in (sim, fr3):
        assert r["sim_error"] == "" and float(r["sim_time"]) > 1.0, r
        assert {"path_progress", "band_path_fraction", "band_time_fraction"} <= set(r), r
    # the FR3 trial ran the kernel to the task's timeout (the smoke config's 2 s): the probe touched
    # (band time counted), pressed into the band and progressed along the true path
    assert float(fr3["sim_time"]) == float(sim["sim_time"]) == 2.0, (sim, fr3)
    assert float(fr3["path_progress"]) > 0.05 and float(fr3["band_time_fraction"]) > 0.3, fr3
    assert float(fr3["peak_force"]) > 6.0, fr3
    with open(tmp_path / "summary.csv") as f:
        assert [r["condition"] for r in csv.DictReader(f)] == ["nominal", "franky_fr3"]
    capsys.readouterr()
    assert transfer_main(args + ["--conditions", "nominal,tilt"]) == 2
    err = capsys.readouterr().err
    assert "--conditions tilt: not for task 'surface_following'" in err and "allows: nominal,friction_0.5" in err
    assert "franky_fr3" in err.split("allows:")[1] and "Traceback" not in err


@pytest.mark.long
def test_surface_following_deploys_through_the_cli_against_the_cell(cells, surface_artifacts, tmp_path):
    """`python -m parl.deploy.franky_cell --policy ART` builds the plate and probe of a
    surface-following export and prints its goal and tool; `parl.deploy ART ... --dry-run` with
    them passes (the robot-state observer of the task is found by name, the workspace placed from
    the goal estimate)."""
    import os
    import re
    import signal
    import subprocess
    import sys

    from test_entry_points import ROOT

    art, _ = surface_artifacts
    cells.close()
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1"}
    cell = subprocess.Popen([sys.executable, "-m", "parl.deploy.franky_cell", "--policy", str(art), "--safety-out",
                             str(tmp_path / "cell.json")], cwd=tmp_path, env=env, text=True, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    try:
        first = cell.stdout.readline()
        assert first.startswith("franky-sim cell on 127.0.0.1: plate top centre"), first + cell.stderr.read()[-2000:]
        tool = re.search(r"tool \[([^\]]+)\]", first).group(1).split(",")
        goal = re.search(r"below the surface\): \[([^\]]+)\]", first).group(1).split(",")
        assert [float(v) for v in tool] == [0.0, 0.0, 0.115]
        p = subprocess.run([sys.executable, "-m", "parl.deploy", str(art), "--robot", "franky", "--host", "127.0.0.1",
                            "--safety", str(tmp_path / "cell.json"), "--goal", *goal, "--tool", *tool,
                            "--realtime", "ignore", "--dry-run"], cwd=tmp_path, env=env, capture_output=True,
                           text=True, timeout=300)
        assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
        assert "task 'surface_following'" in p.stdout and "dry run passed; nothing was commanded" in p.stdout, p.stdout
    finally:
        cell.send_signal(signal.SIGTERM)
        rc = cell.wait(timeout=60)
    assert rc == 0, cell.stderr.read()[-2000:]


def test_the_readmes_simulated_cell_commands_run_as_printed(cells, smoke_artifact, tmp_path):
    """README.md's two deploy-without-a-robot commands, ART the smoke export: the cell module in
    one process, the installed `parl-deploy` console script's dry run in another. The goal the
    cell prints is the README's --goal; the dry run passes and commands nothing; SIGTERM ends the
    cell with exit 0."""
    import os
    import re
    import shlex
    import signal
    import subprocess
    import sys

    from test_entry_points import ROOT, _console_script

    lines = [shlex.split(line, comments=True) for line in (ROOT / "README.md").read_text().splitlines()
             if line.startswith(("python -m parl.deploy.franky_cell", "parl-deploy "))]
    cell_cmd = next(w for w in lines if w[:3] == ["python", "-m", "parl.deploy.franky_cell"])
    deploy_cmd = next(w for w in lines if w[:1] == ["parl-deploy"] and "127.0.0.1" in w)
    art = lambda words: [str(smoke_artifact) if w == "ART" else w for w in words]
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1"}
    cells.close()                                   # the port is the subprocess cell's now
    cell = subprocess.Popen([sys.executable, *art(cell_cmd)[1:]], cwd=tmp_path, env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        first = cell.stdout.readline()              # printed once the server listens
        assert first.startswith("franky-sim cell on 127.0.0.1"), first + cell.stderr.read()[-2000:]
        goal = [float(v) for v in re.search(r"insertion: \[([^\]]+)\]", first).group(1).split(",")]
        i = deploy_cmd.index("--goal")
        assert np.allclose([float(v) for v in deploy_cmd[i + 1:i + 4]], goal, atol=5e-4), (deploy_cmd, first)
        (tmp_path / "bin").mkdir()
        exe = _console_script(tmp_path / "bin", "parl-deploy")   # as pip writes it
        p = subprocess.run([str(exe), *art(deploy_cmd)[1:]], cwd=tmp_path, env=env, capture_output=True,
                           text=True, timeout=300)
        assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
        assert "dry run passed; nothing was commanded" in p.stdout and "[FAIL]" not in p.stdout, p.stdout
    finally:
        cell.send_signal(signal.SIGTERM)
        rc = cell.wait(timeout=60)
    assert rc == 0, cell.stderr.read()[-2000:]


# -- the FR3's joint friction: what it does to a static hold and a press ---------------------------
@pytest.mark.long
def test_the_fr3s_joint_friction_holds_the_tip_off_the_reference_and_adds_normal_force(cells):
    """franky-sim's FR3 MJCF gives its joints Coulomb friction (frictionloss up to 1.137 N m; parl's
    Panda has none). At the policies' K = 1000 N/m it holds the probe millimetres off a reference in
    free space and presses harder than K * depth on the plate (measured 2.98 mm and 10.07 N for
    8 N at the surface cell's start); with the friction removed (joint_friction=0) both come back:
    the error under 0.5 mm, the force within 0.5 N of K * depth. The scale is checked."""
    from parl.tasks.surface_following.rules import SurfaceFollowingConfig

    cells.close()
    K, D = np.full(3, 1000.0), np.full(3, 2 * np.sqrt(3000.0))
    found = {}
    for scale in (1.0, 0.0):
        with FrankySimCell(task=SurfaceFollowingConfig(), joint_friction=scale) as c:
            assert (c.m.dof_frictionloss.max() > 1.0) == (scale == 1.0)
            robot = c.connect((K, D))
            robot.start()
            free = c.nominal_origin + np.array([0.0, 0.0, 0.01])
            robot.move_to(free, speed=0.03)

            def hold(x, n=200):
                tips, fz = [], []
                for _ in range(n):
                    robot.read_state()
                    robot.command(x, np.zeros(3))
                    tips.append(c.tip_pos())
                    fz.append(c.wrench()[2])
                return np.mean(tips[-50:], axis=0), float(np.mean(fz[-50:]))

            tip, _ = hold(free)
            _, f_n = hold(c.nominal_origin - np.array([0.0, 0.0, 0.008]))
            robot.hold()
            found[scale] = (float(np.linalg.norm(free - tip)), f_n)
    (err_f, force_f), (err_0, force_0) = found[1.0], found[0.0]
    assert err_f > 1.5e-3 and force_f > 9.0, found          # the friction's offset and extra force
    assert err_0 < 0.5e-3 and abs(force_0 - 8.0) < 0.5, found
    with pytest.raises(ValueError, match="joint_friction=-1"):
        FrankySimCell(joint_friction=-1)
