"""An exported policy is data: loading it runs nothing the files chose, and the runtime's bounds
are the robot owner's (parl.deploy.safety), which a policy file may only tighten.

* A planted pickle payload (an object whose __reduce__ creates a marker file) in each file the
  loaders read -- policy.pt2's sample inputs, policy.safetensors, policy.json -- never runs:
  the runtime loads or refuses with a clear message, the marker file never appears. A control
  shows the payload is live: torch.export.load on the same archive creates the marker.
* Tampered policies are refused or held to the owner's bounds: applies=[] with a changed gain,
  a NaN bound, policy.json not matching the weights' or the archive's hash, an unknown
  interface cls (no import happens), and a 1 m tip jump between two states stops the episode.
"""
from __future__ import annotations

import builtins
import hashlib
import io
import json
import math
import shutil
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch

from parl.deploy.robot import RobotState, SafetyStop
from parl.deploy.runtime import PolicyRuntime, load_artifact, run_robot_episode
from parl.deploy.safety import FIELDS, DeploymentSafety, load_safety, simulation_cell
from parl.deploy.sim_robot import SimRobot
from parl.deploy.weights import WeightsError, read_weights, write_weights
from parl.export import export, write_artifact

from conftest import smoke_run  # noqa: E402


class Payload:
    """Unpickling this creates `marker` (a stand-in for any code a file could run)."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return builtins.open, (self.marker, "w")


def resign(art: Path, spec: dict) -> None:
    """Rewrite the artifact consistently around an edited policy.json (what someone editing it on
    purpose would do: the weights re-hashed, the archive dropped), so a test reaches the checks
    behind the hash check."""
    tensors, _ = read_weights(art / "policy.safetensors")
    write_artifact(art, spec, tensors, program=None)


def for_robot_period(art: Path, out: Path, period: float) -> Path:
    """A copy of the artifact written for a robot whose control period is `period` s (the runtime
    runs at the robot's period and refuses a policy.json that states another)."""
    shutil.copytree(art, out)
    spec = json.loads((out / "policy.json").read_text())
    spec["timing"]["command_period_s"] = period
    resign(out, spec)
    return out


@pytest.fixture(scope="module")
def art(tmp_path_factory):
    run = smoke_run("apf", tmp_path_factory.getbasetemp() / "smoke_runs")
    return export(run, "best", tmp_path_factory.mktemp("apf_trust"))


@pytest.fixture
def copy(art, tmp_path):
    dst = tmp_path / "art"
    shutil.copytree(art, dst)
    return dst


def spec_of(a: Path) -> dict:
    return json.loads((a / "policy.json").read_text())


def cell(a: Path) -> DeploymentSafety:
    ref = spec_of(a)["reference"]
    top = np.array(ref["sim_nominal_hole_top"])
    return simulation_cell(top + ref["workspace"]["low"], top + ref["workspace"]["high"])


def runtime(a: Path, safety=None) -> PolicyRuntime:
    top = np.array(spec_of(a)["reference"]["sim_nominal_hole_top"])
    return PolicyRuntime(a, top - [0.0, 0.0, 0.02], safety=safety or cell(a), workspace_origin=top)


# -- loaders run no code ------------------------------------------------------------------------
def plant_in_archive(pt2: Path, marker: Path) -> None:
    """Replace policy.pt2's pickled sample inputs with the payload (the rest untouched)."""
    buf = io.BytesIO()
    torch.save(Payload(marker), buf)
    src = pt2.read_bytes()
    with zipfile.ZipFile(io.BytesIO(src)) as zin, zipfile.ZipFile(pt2, "w", zipfile.ZIP_STORED) as zout:
        names = zin.namelist()
        target = [n for n in names if n.endswith("sample_inputs/model.pt")]
        assert len(target) == 1, names
        for n in names:
            zout.writestr(zin.getinfo(n), buf.getvalue() if n == target[0] else zin.read(n))


def test_payload_in_the_archive_does_not_run(copy, tmp_path):
    marker = tmp_path / "pwned_pt2"
    plant_in_archive(copy / "policy.pt2", marker)
    rt = runtime(copy)                               # loads: the archive's pickles are never opened
    assert not marker.exists()
    assert rt.policy(torch.zeros(1, rt.obs_dim)).shape == (1, rt.interface.action_dim)
    # control: the payload is live -- torch.export.load (what the runtime used to call) runs it
    try:
        torch.export.load(str(copy / "policy.pt2"))
    except Exception:   # noqa: BLE001 - it may fail after running the payload; the marker tells
        pass
    assert marker.exists(), "the planted payload is inert: this test would not detect a loader that unpickles"


@pytest.mark.parametrize("victim", ["policy.safetensors", "policy.json"])
def test_payload_as_weights_or_spec_is_refused(copy, tmp_path, victim):
    marker = tmp_path / f"pwned_{victim}"
    buf = io.BytesIO()
    torch.save({"weights": Payload(marker)}, buf)
    (copy / victim).write_bytes(buf.getvalue())
    err = WeightsError if victim == "policy.safetensors" else ValueError
    with pytest.raises(err, match="not a float32 safetensors|not a JSON") as e:
        load_artifact(copy)
    assert "\n" not in str(e.value) and victim in str(e.value)
    with pytest.raises(err):
        runtime(copy)
    assert not marker.exists()


def test_weights_reader_refuses_malformed_files(copy):
    w = copy / "policy.safetensors"
    good = w.read_bytes()
    n = int.from_bytes(good[:8], "little")
    header = json.loads(good[8:8 + n])
    cases = {
        "truncated": good[:-4],
        "huge header length": (10 ** 12).to_bytes(8, "little") + good[8:],
        "other dtype": None,
    }
    name = next(k for k in header if k != "__metadata__")
    h = dict(header)
    h[name] = dict(h[name], dtype="F64")
    t = json.dumps(h).encode()
    cases["other dtype"] = len(t).to_bytes(8, "little") + t + good[8 + n:]
    for why, raw in cases.items():
        w.write_bytes(raw)
        with pytest.raises(WeightsError, match="not a float32 safetensors"):
            read_weights(w)
    w.write_bytes(good)
    tensors, meta = read_weights(w)
    assert "policy.json.sha256" in meta and all(v.dtype == np.float32 for v in tensors.values())


# -- the three files must be one export ---------------------------------------------------------
def test_edited_policy_json_is_refused(copy):
    spec = spec_of(copy)
    spec["reference"]["v_max"] = 3.0
    (copy / "policy.json").write_text(json.dumps(spec, indent=2) + "\n")
    with pytest.raises(ValueError, match="sha256.*refusing the policy"):
        runtime(copy)


def test_archive_with_another_policy_json_is_refused(copy, art):
    resign(copy, {**spec_of(copy), "note": "edited"})          # weights re-hashed, archive dropped
    runtime(copy)                                              # consistent: loads
    shutil.copy(art / "policy.pt2", copy / "policy.pt2")        # the archive of the original export
    with pytest.raises(ValueError, match="policy.pt2: its embedded policy.json differs"):
        runtime(copy)


# -- tampered policies --------------------------------------------------------------------------
def test_applies_empty_with_changed_gain_is_held_to_the_cells_bounds(copy):
    """The issue's case: applies=[] and a changed gain made 21 m/s commands pass. Now the
    owner's v_max / l_max bind whatever applies says, and a gain beyond k_max is refused."""
    spec = spec_of(copy)
    spec["reference"]["applies"] = []
    spec["controller"]["stiffness"] = [1900.0] * 3            # within the cell's k_max (2000 N/m)
    resign(copy, spec)
    robot = SimRobot(seed=0)
    robot.reset()
    safety = robot.safety
    rt = PolicyRuntime(copy, robot.goal_hat, safety=safety, workspace_origin=robot.nominal_hole_top)
    assert (rt.limits.v_max, rt.limits.l_max) == (safety.v_max, safety.l_max)
    log = run_robot_episode(robot, rt, 300, done=lambda: robot.done)
    assert np.linalg.norm(log["xdot_d"], axis=1).max() <= safety.v_max * (1 + 1e-12)
    assert np.linalg.norm(log["x_d"] - log["tip_pos"], axis=1).max() <= safety.l_max * (1 + 1e-12)
    spec["controller"]["stiffness"] = [1e5] * 3
    resign(copy, spec)
    with pytest.raises(ValueError, match="controller: nominal gains beyond the cell's bounds: stiffness"):
        PolicyRuntime(copy, robot.goal_hat, safety=safety, workspace_origin=robot.nominal_hole_top)


@pytest.mark.parametrize("path", [("reference", "v_max"), ("reference", "l_max"), ("controller", "damping_ratio")])
def test_nan_bound_in_the_policy_is_an_error(copy, path):
    spec = spec_of(copy)
    spec[path[0]][path[1]] = float("nan")
    text = json.dumps(spec, indent=2)               # json writes NaN: what a hand edit produces
    assert "NaN" in text
    tensors, _ = read_weights(copy / "policy.safetensors")
    raw = (text + "\n").encode()
    (copy / "policy.json").write_bytes(raw)         # re-signed by hand (write_artifact refuses NaN)
    (copy / "policy.pt2").unlink()
    write_weights(copy / "policy.safetensors", tensors, {"policy.json.sha256": hashlib.sha256(raw).hexdigest()})
    with pytest.raises(ValueError, match="NaN is not a number"):
        runtime(copy)
    spec[path[0]][path[1]] = None                   # what allow_nan=False exports would write
    resign(copy, spec)
    with pytest.raises(ValueError, match=f"{path[1]}=None: allowed: a finite number"):
        runtime(copy)


@pytest.mark.parametrize("key,value,match", [
    ("v_max", float("nan"), "v_max=nan: allowed: a finite number > 0"),
    ("l_max", None, "l_max=None: allowed: a finite number > 0"),
    ("max_tip_jump", -1.0, "max_tip_jump=-1.0"),
    ("k_max", [2000.0, float("inf"), 2000.0], "k_max="),
    ("workspace_low", [0.0, 0.0], "workspace_low="),
])
def test_owner_bounds_nan_or_missing_are_errors(art, key, value, match):
    d = cell(art).to_dict()
    d[key] = value
    with pytest.raises(ValueError, match=match):
        DeploymentSafety.from_dict(d)
    d = cell(art).to_dict()
    del d[key]
    with pytest.raises(ValueError, match=rf"missing keys \['{key}'\]"):
        DeploymentSafety.from_dict(d)


def test_owner_file_round_trip_and_unknown_keys(art, tmp_path):
    d = cell(art).to_dict()
    (tmp_path / "cell.json").write_text(json.dumps(d))
    assert load_safety(tmp_path / "cell.json").to_dict() == d and set(d) == set(FIELDS)
    (tmp_path / "cell.json").write_text(json.dumps({**d, "v_mx": 1.0}))
    with pytest.raises(ValueError, match=r"unknown keys \['v_mx'\]"):
        load_safety(tmp_path / "cell.json")
    (tmp_path / "cell.json").write_text(json.dumps({**d, "v_max": float("nan")}))
    with pytest.raises(ValueError, match="v_max=nan"):
        load_safety(tmp_path / "cell.json")


def test_unknown_interface_cls_imports_nothing(copy, tmp_path, monkeypatch):
    marker = tmp_path / "imported"
    pkg = tmp_path / "evil_pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text(f"open({str(marker)!r}, 'w').close()\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    for name, cls in [("apf", "evil_pkg.Interface"), ("evil", "evil_pkg.Interface")]:
        spec = spec_of(copy)
        spec["interface"]["name"] = name
        spec["interface"]["kwargs"]["cls"] = cls
        resign(copy, spec)
        with pytest.raises(ValueError, match="imports no module a policy file names"):
            runtime(copy)
    assert not marker.exists() and "evil_pkg" not in sys.modules


# -- the task a policy file names ----------------------------------------------------------------
def test_the_task_is_looked_up_by_name_and_its_class_only_if_allowed(copy, tmp_path, monkeypatch):
    """policy.json task.name selects the observer from the task registry; an unknown name is
    refused naming the field; task.cls is imported only once the user allowed its module
    (parl.code_trust), so a planted module never runs from the file alone."""
    assert spec_of(copy)["task"]["name"] == "peg_in_hole"
    rt = runtime(copy)
    assert rt.task_name == "peg_in_hole" and rt.notes == []
    assert type(rt.observer).__name__ == "PegInHoleObserver"
    marker = tmp_path / "imported"
    pkg = tmp_path / "evil_task"
    pkg.mkdir()
    (pkg / "__init__.py").write_text(f"open({str(marker)!r}, 'w').close()\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delenv("PARL_ALLOW_CODE", raising=False)
    spec = spec_of(copy)
    spec["task"]["name"] = "evil"
    resign(copy, spec)
    with pytest.raises(ValueError, match=r"policy.json task.name='evil': no registered task.*allowed: .*peg_in_hole"):
        runtime(copy)
    spec["task"]["cls"] = "evil_task.Task"
    resign(copy, spec)
    with pytest.raises(ValueError, match=r"policy.json task.cls='evil_task.Task' names code outside parl.*--allow-code evil_task"):
        runtime(copy)
    assert not marker.exists() and "evil_task" not in sys.modules
    monkeypatch.setenv("PARL_ALLOW_CODE", "evil_task")           # allowed: imported, but not a Task
    with pytest.raises(ValueError, match=r"policy.json task.cls='evil_task.Task': cannot import it"):
        runtime(copy)
    assert marker.exists()


def test_a_policy_file_without_a_task_name_reads_as_peg_in_hole_with_a_note(copy):
    """Exports before policy files named their task (docs/results holds some) load as peg-in-hole,
    saying so; the observation is the same as with the name."""
    named = runtime(copy)
    spec = spec_of(copy)
    del spec["task"]["name"]
    resign(copy, spec)
    with pytest.warns(UserWarning, match="names no task .*read as 'peg_in_hole'"):
        old = runtime(copy)
    assert old.task_name == "peg_in_hole" and len(old.notes) == 1
    top = np.array(spec["reference"]["sim_nominal_hole_top"])
    s = RobotState(0.0, top + [0.001, -0.002, 0.03], np.array([0.01, 0.0, -0.02]), np.arange(6.0))
    for a, b in zip(old.tick(s), named.tick(s)):                     # a decision tick
        assert (a is None and b is None) or np.array_equal(a, b)
    np.testing.assert_array_equal(old.last_observation, named.last_observation)
    # the default workspace origin comes from the task's parameters: the hole top above the goal
    d = PolicyRuntime(copy, top - [0.0, 0.0, 0.02], safety=cell(copy))
    np.testing.assert_allclose(d.limits.ws_low, old.limits.ws_low, atol=1e-12)


def test_the_cells_workspace_tightens_and_must_overlap(art):
    c = cell(art)
    small = DeploymentSafety.from_dict({**c.to_dict(), "workspace_high": (c.workspace_high - [0.05, 0.0, 0.0]).tolist()})
    rt = runtime(art, small)
    np.testing.assert_array_equal(rt.limits.ws_high, np.minimum(small.workspace_high, rt.limits.ws_high))
    assert rt.limits.ws_high[0] == small.workspace_high[0]
    away = DeploymentSafety.from_dict({**c.to_dict(), "workspace_low": (c.workspace_low + 1.0).tolist(),
                                       "workspace_high": (c.workspace_high + 1.0).tolist()})
    with pytest.raises(ValueError, match="does not overlap"):
        runtime(art, away)


# -- implausible states stop the episode --------------------------------------------------------
def _states(top):
    p = top + np.array([0.0, 0.0, 0.03])
    return p, (lambda t, q: RobotState(t, q, np.zeros(3), np.zeros(6)))


def _state(t, p, v=(0.0, 0.0, 0.0), w=(0.0,) * 6, **joints):
    return RobotState(t, p, np.asarray(v, float), np.asarray(w, float), **joints)


@pytest.mark.parametrize("case,match", [
    ("jump", r"the tip jumped 1000\.0 mm in 10\.0 ms > max_tip_jump"),
    ("late", r"late state: 200\.0 ms since the previous one > command_timeout 50\.0 ms"),
    ("stale", "stale state: time"),
    ("nan", "implausible state: RobotState.tip_pos: non-finite"),
    # the cases: each ran 150 commands before; now each stops at once, naming field and value
    ("slow clock", r"RobotState.time advanced 0\.001 ms in one tick < 0\.5 x the robot's 10 ms period"),
    ("force", r"RobotState.wrench force \|\|f\|\| = 1e\+06 N > max_force 1000 N"),
    ("torque", r"RobotState.wrench torque \|\|tau\|\| = 1e\+39 N m > max_torque 100 N m"),
    ("tip speed", r"RobotState.tip_vel \|\|v\|\| = 1e\+06 m/s > max_tip_speed 2\.5 m/s"),
    ("joint position", r"RobotState.q\[3\] = 1 rad outside the arm's joint range \[-3\.0718, -0\.0698\]"),
    ("joint speed", r"RobotState.dq\[0\] = -40 rad/s beyond 1\.5 x the arm's joint speed limit 2\.62 rad/s"),
])
def test_implausible_state_stops_with_one_line(art, case, match):
    top = np.array(spec_of(art)["reference"]["sim_nominal_hole_top"])
    rt = runtime(art)
    p, st = _states(top)
    rt.tick(st(0.0, p))
    obs = rt.last_observation.copy()
    q = np.array([0.0, 0.0, 0.0, -2.0, 0.0, 2.0, 0.8])
    nxt = {"jump": st(0.01, p + [0.0, 0.0, 1.0]), "late": st(0.2, p), "stale": st(0.0, p),
           "nan": st(0.01, p + [math.nan, 0.0, 0.0]), "slow clock": st(1e-6, p),
           "force": _state(0.01, p, w=[0.0, 0.0, 1e6, 0.0, 0.0, 0.0]),
           "torque": _state(0.01, p, w=[0.0, 0.0, 0.0, 1e39, 0.0, 0.0]),
           "tip speed": _state(0.01, p, v=[1e6, 0.0, 0.0]),
           "joint position": _state(0.01, p, q=q + [0.0, 0.0, 0.0, 3.0, 0.0, 0.0, 0.0], dq=np.zeros(7)),
           "joint speed": _state(0.01, p, q=q, dq=[-40.0, 0, 0, 0, 0, 0, 0])}[case]
    with pytest.raises(SafetyStop, match=match) as e:
        rt.tick(nxt)
    assert "\n" not in str(e.value) and rt.ticks == 1
    np.testing.assert_array_equal(rt.last_observation, obs)       # the policy never saw it
    rt.tick(_state(0.01, p, q=q, dq=np.zeros(7)))                 # a plausible state with joints: believed
    assert rt.ticks == 2


def test_a_1e39_state_is_stopped_as_a_state_not_blamed_on_the_policy(art):
    """The issue's case: a 1e39 wrench became inf in the observation and the stop said 'policy
    returned nan'. Now the state stops, naming the field, and the policy is never queried."""
    top = np.array(spec_of(art)["reference"]["sim_nominal_hole_top"])
    rt = runtime(art)
    p, _ = _states(top)
    asked = []
    act = rt.act
    rt.act = lambda o: (asked.append(o), act(o))[1]
    with pytest.raises(SafetyStop, match=r"implausible state: RobotState.wrench force \|\|f\|\| = 1\.73205e\+39 N > max_force") as e:
        rt.tick(_state(0.0, p, w=[1e39] * 6))
    assert "policy" not in str(e.value) and asked == [] and rt.ticks == 0


def test_the_period_is_the_robots_never_the_files(copy):
    """The issue's case: rewriting timing.command_period_s made the runtime integrate the bounded
    reference over that period while the robot ticks every 10 ms (0.15-1.62 m/s under a 0.03 m/s
    cell). Now the file is refused naming field, value and the robot's period; a robot of another
    period is refused by run_robot_episode; and a command moving the equilibrium by more than
    v_max * period stops, whatever xdot_d says."""
    from parl.deploy.runtime import check_robot

    spec = spec_of(copy)
    for bad in (0.05, 0.1, 0.5):
        spec["timing"]["command_period_s"] = bad
        resign(copy, spec)
        with pytest.raises(ValueError, match=rf"timing\.command_period_s={bad} s differs from the robot's control "
                                             r"period 0\.01 s") as e:
            runtime(copy)
        assert "\n" not in str(e.value)
    spec["timing"]["command_period_s"] = 0.01
    resign(copy, spec)
    rt = runtime(copy)
    assert rt.period == 0.01
    with pytest.raises(ValueError, match=r"robot's control period 0\.016 s differs from the runtime's 0\.01 s"):
        check_robot(SimRobot(steps_per_command=16), rt)
    with pytest.raises(ValueError, match="command_period=0: allowed"):
        PolicyRuntime(copy, [0.5, 0.0, 0.18], safety=cell(copy), command_period=0)
    # a reference integrating over 10 periods (what the old runtime did for command_period_s=0.1)
    robot = SimRobot(seed=0)
    robot.reset()
    rt = PolicyRuntime(copy, robot.goal_hat, safety=robot.safety, workspace_origin=robot.nominal_hole_top,
                       command_period=robot.command_period)
    rt.reference.dt = 10 * rt.period
    with pytest.raises(SafetyStop, match=r"unsafe command not sent: \|\|x_d - x_d_prev\|\| = .* in one 10 ms "
                                         r"period > v_max \* period = 0\.0003 m") as e:
        run_robot_episode(robot, rt, 50)
    assert len(e.value.log["time"]) < 50


def test_episode_stop_writes_the_trajectory_and_holds(art, tmp_path):
    """run_robot_episode: a 1 m jump mid-episode -> nothing more commanded, hold() called, the
    log so far written with the reason."""
    robot = SimRobot(seed=0)
    robot.reset()

    class Jumpy:
        integration = robot.integration

        def __init__(self):
            self.n, self.commands, self.held = 0, 0, False

        def read_state(self):
            s = robot.read_state()
            self.n += 1
            return s if self.n < 20 else RobotState(s.time, s.tip_pos + [0.0, 1.0, 0.0], s.tip_vel, s.wrench)

        def command(self, *a):
            self.commands += 1
            robot.command(*a)

        def hold(self):
            self.held = True

    j = Jumpy()
    rt = PolicyRuntime(art, robot.goal_hat, safety=robot.safety, workspace_origin=robot.nominal_hole_top)
    path = tmp_path / "stop.npz"
    with pytest.raises(SafetyStop, match=r"the tip jumped 99\d\.\d mm") as e:
        run_robot_episode(j, rt, 100, trajectory_path=path)
    assert j.commands == 19 and j.held and len(e.value.log["time"]) == 19
    saved = np.load(path)
    assert "jumped" in str(saved["stop_reason"]) and saved["tip_pos"].shape == (19, 3)
