"""parl.deploy: PolicyRuntime (exported policy + numpy interface law + bounded reference) driving
SimRobot (the RobotInterface over the MuJoCo simulation).

* With the same hole offset, zero noise and the same policy, the runtime's peg trajectory is the
  training env's (TorchRL, deterministic actor) trajectory, tick for tick.
* Over whole episodes at 100 Hz, every command obeys ||xdot_d|| <= v_max, ||x_d - p|| <= l_max
  and x_d in the workspace, including under constant worst-case actions that drive each bound
  active, and nothing is NaN.
* The runtime imports neither TorchRL, TensorDict, Hydra, OmegaConf, MuJoCo nor gymnasium.
* For the same state, the training env's observation, the layout policy.json describes and the
  runtime's observation are the same float32 vector (one definition: parl.tasks.peg_in_hole).
"""
from __future__ import annotations

import dataclasses
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf
from torch import nn
from torchrl.envs.utils import ExplorationType, set_exploration_type

from parl.agents.sac import make_actor_critic
from parl.config import env_kwargs, validate
from parl.deploy.robot import RobotInterface, RobotState
from parl.deploy.robot import SafetyStop
from parl.deploy.runtime import PolicyRuntime, run_robot_episode
from parl.deploy.safety import simulation_cell
from parl.deploy.sim_robot import SimRobot
from parl.envs.factory import make_env
from parl.export import export
from parl.interfaces import INTERFACES

from conftest import smoke_run  # noqa: E402  (shared with test_export/test_deploy)

ROOT = Path(__file__).resolve().parents[1]
FAST = ["budget.amount=1000", "eval.every=1000"]   # baselines: ~60 decisions
OVERRIDES = {"apf": [], "tcp_vel": FAST, "tcp_pose": FAST, "vices": FAST}



@pytest.fixture(scope="module")
def artifacts(tmp_path_factory):
    base = tmp_path_factory.getbasetemp() / "smoke_runs"
    out = {}
    for a, ov in OVERRIDES.items():
        run = smoke_run(a, base, ov)
        out[a] = (run, export(run, "best", tmp_path_factory.mktemp(f"{a}_artifact")))
    return out


def cell_of(art: Path):
    """The simulated cell's bounds (SimRobot.safety) for an artifact's nominal hole top."""
    ref = json.loads((art / "policy.json").read_text())["reference"]
    top = np.array(ref["sim_nominal_hole_top"])
    return simulation_cell(top + ref["workspace"]["low"], top + ref["workspace"]["high"])


def check_bounds(log: dict, limits) -> None:
    for k, v in log.items():
        assert np.all(np.isfinite(v)), f"non-finite {k}"
    speed = np.linalg.norm(log["xdot_d"], axis=1)
    lead = np.linalg.norm(log["x_d"] - log["tip_pos"], axis=1)
    assert speed.max() <= limits.v_max * (1 + 1e-12), speed.max()
    assert lead.max() <= limits.l_max * (1 + 1e-12), lead.max()
    assert np.all(log["x_d"] >= limits.ws_low) and np.all(log["x_d"] <= limits.ws_high)


# -- runtime == training env ------------------------------------------------------------------
def env_rollout(run: Path, task, offset, n_decisions: int):
    """Deterministic training actor in the TorchRL env: (1 kHz trajectory, observations per decision)."""
    cfg = OmegaConf.load(run / "config.yaml")
    kw = {**env_kwargs(cfg), "task": task}
    env = make_env(**kw)
    actor, _ = make_actor_critic(env, list(cfg.algo.hidden_sizes))
    actor.load_state_dict(torch.load(run / "best.pt", weights_only=True)["actor"])
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        td = env.rollout(n_decisions, actor, tensordict=env.reset(hole_offset=offset), auto_reset=False,
                         break_when_any_done=True)
    return env.base_env.episode_trajectory(), td["observation"].numpy(), kw


@pytest.mark.parametrize("action,steps,n_decisions,atol", [
    ("apf", 10, 3, 1e-7),       # 100 Hz: APF's own reference period; 3 decisions = 6 s = 600 ticks
    ("tcp_vel", 16, 60, 1e-5),  # a 16 ms robot gives the baselines their training schedule
    ("vices", 16, 60, 1e-5),    # ... and exercises the variable-gain path (K, D per decision)
])
def test_runtime_reproduces_training_env(artifacts, tmp_path, action, steps, n_decisions, atol):
    run, art = artifacts[action]
    if steps != 10:     # the runtime runs at the robot's period: a policy file written for a 16 ms robot
        from test_deploy_trust import for_robot_period
        art = for_robot_period(art, tmp_path / "art", steps * 1e-3)
    cfg = OmegaConf.load(run / "config.yaml")
    task = dataclasses.replace(env_kwargs(cfg)["task"], frozen_noise=True, timeout=10.0)
    offset = (0.012, -0.007)
    tr_env, obs_env, kw = env_rollout(run, task, offset, n_decisions)

    robot = SimRobot(task, kw["gains"], steps_per_command=steps)
    assert isinstance(robot, RobotInterface)
    robot.reset(hole_offset=offset)
    rt = PolicyRuntime(art, robot.goal_hat, safety=robot.safety, workspace_origin=robot.nominal_hole_top,
                       command_period=robot.command_period)
    assert rt.exact_timing and rt.period == robot.command_period
    seen = []
    act = rt.act
    rt.act = lambda o: (seen.append(o.copy()), act(o))[1]
    n_ticks = len(tr_env["t"]) // steps
    assert n_ticks * steps == len(tr_env["t"])
    log = run_robot_episode(robot, rt, n_ticks)
    tr_rt = robot.trajectory()

    assert rt.decisions == n_decisions == len(obs_env)
    assert len(tr_rt["t"]) == len(tr_env["t"])
    # The first observation is the reset state: bitwise the env's. Later ones differ by the env's
    # convention of observing the last recorded tick (1 ms before the decision) vs the robot's
    # current state, i.e. by ~1 ms of motion (goal_rel: v dt / 0.05 m < 1e-3; tcp_vel: a dt / v_max).
    np.testing.assert_array_equal(seen[0], obs_env[0])
    np.testing.assert_allclose(np.array(seen), obs_env, atol=2e-2, rtol=0)
    np.testing.assert_allclose(tr_rt["pos"], tr_env["pos"], atol=atol, rtol=0)
    np.testing.assert_allclose(tr_rt["x_d"], tr_env["x_d"], atol=atol, rtol=0)
    path = np.linalg.norm(np.diff(tr_env["pos"], axis=0), axis=1).sum()
    assert path > 1e-3, "the peg barely moved: the comparison would be vacuous"
    check_bounds(log, rt.limits)


# -- one observation definition: env == policy.json layout == runtime ---------------------------
@pytest.mark.parametrize("action", sorted(INTERFACES))   # every registered interface
def test_env_export_runtime_observations_agree(artifacts, action):
    """At every decision of an episode (noise frozen, so the state determines the observation):
    the env's flat observation equals the runtime's for the same robot state and applied action,
    and each robot-state entry of policy.json's layout reads back as its value / scale there."""
    from torchrl.envs.utils import step_mdp

    run, art = artifacts[action]
    cfg = OmegaConf.load(run / "config.yaml")
    task = dataclasses.replace(env_kwargs(cfg)["task"], frozen_noise=True, timeout=10.0)
    env = make_env(**{**env_kwargs(cfg), "task": task})
    base, sim = env.base_env, env.base_env.sim
    layout = json.loads((art / "policy.json").read_text())["observation"]["keys"]
    td = env.reset(hole_offset=(0.004, -0.003))
    rt = PolicyRuntime(art, sim.goal_hat.copy(), safety=simulation_cell(sim.ws_low, sim.ws_high),
                       workspace_origin=sim.scene.nominal_hole_pos)
    gen = torch.Generator().manual_seed(0)
    for decision in range(3):
        obs_env = td["observation"].numpy()
        state = RobotState(time=sim.tick * sim.dt, tip_pos=sim.tip_pos.copy(), tip_vel=sim.tip_vel.copy(),
                           wrench=sim.sensor.read().copy())
        rt.interface.action = base.interface.action.copy()     # the physical action now applied
        np.testing.assert_array_equal(rt.observation(state), obs_env, err_msg=f"decision {decision}")
        values = {"goal_rel": sim.goal_hat - state.tip_pos, "wrench": state.wrench, "tcp_vel": state.tip_vel}
        described = [e for e in layout if e["source"] == "robot_state"]
        assert {e["key"] for e in described} == set(values) & set(base.interface.obs_keys)
        for e in described:
            expected = (values[e["key"]] / np.asarray(e["scale"])).astype(np.float32)
            np.testing.assert_array_equal(obs_env[e["offset"]:e["offset"] + e["dim"]], expected, err_msg=e["key"])
        td = env.step(td.set("action", torch.rand(base.interface.action_dim, generator=gen) * 2 - 1))
        assert not bool(td["next", "done"]), "the episode ended before the comparison was done"
        td = step_mdp(td)
    assert np.linalg.norm(sim.tip_pos - sim.start_tip) > 1e-4, "the peg did not move: a vacuous comparison"


def test_runtime_damping_is_the_controllers():
    """The runtime's gains (TranslationalGains from policy.json's controller entry) give the
    simulator's D for every stiffness / ratio a variable-impedance law may set (one rule:
    parl.control.damping)."""
    from parl.control.gains import TranslationalGains
    from parl.sim.impedance import ImpedanceGains

    g = ImpedanceGains(stiffness=(800.0, 900.0, 1200.0), damping_ratio=0.7, effective_mass=2.5)
    c = dataclasses.asdict(g)
    rt = TranslationalGains(c["stiffness"], c["damping_ratio"], c["effective_mass"])
    np.testing.assert_array_equal(rt.D, g.damping())          # the nominal gains
    for K, z in [((300.0, 400.0, 5000.0), 0.7), ((300.0, 400.0, 5000.0), (0.5, 1.0, 2.0))]:
        np.testing.assert_array_equal(rt.damping(K, z), g.damping(K, z))
        rt.set(K, z)
        np.testing.assert_array_equal(rt.D, g.damping(K, z))
    np.testing.assert_allclose(g.damping(), 2 * 0.7 * np.sqrt(np.array([800.0, 900.0, 1200.0]) * 2.5), rtol=1e-15)


# -- bounds over whole episodes -----------------------------------------------------------------
@pytest.mark.parametrize("action", ["apf", "tcp_vel", "vices"])
def test_episode_at_100hz_holds_bounds(artifacts, action):
    run, art = artifacts[action]
    kw = env_kwargs(OmegaConf.load(run / "config.yaml"))   # the run's own task: Table I noise, random hole
    robot = SimRobot(kw["task"], kw["gains"], seed=3)
    robot.reset()
    rt = PolicyRuntime(art, robot.goal_hat, safety=robot.safety, workspace_origin=robot.nominal_hole_top)
    log = run_robot_episode(robot, rt, 100_000, done=lambda: robot.done)
    check_bounds(log, rt.limits)
    assert robot.done and (robot.result.timeout or robot.result.success) and not robot.result.sim_error
    n = len(log["time"])
    assert n == int(np.ceil(robot.sim.tick / 10))
    np.testing.assert_allclose(np.diff(log["time"]), 0.01, atol=1e-12)
    expected = {"apf": -(-n // 200), "tcp_vel": -(-n * 10 // 16), "vices": -(-n * 10 // 16)}[action]
    assert abs(rt.decisions - expected) <= 1
    assert rt.exact_timing == (action == "apf")
    assert np.all(np.isfinite(robot.trajectory()["pos"]))


def constant_artifact(src: Path, dst: Path, action) -> Path:
    """A copy of `src` whose network returns `action` (entries in {-1, 0, 1}; +-1 reach the
    safe-tanh clamp +-(1 - 1e-6)) for every observation: one Linear layer, zero weights."""
    from parl.agents.deterministic import DeterministicPolicy, network_description
    from parl.export import export_program, write_artifact
    spec = json.loads((src / "policy.json").read_text())
    obs_dim, a = spec["policy"]["input_dim"], torch.as_tensor(action, dtype=torch.float32)
    lin = nn.Linear(obs_dim, 2 * len(a))
    with torch.no_grad():
        lin.weight.zero_()
        lin.bias.copy_(torch.cat([20.0 * a, torch.zeros_like(a)]))
    module = DeterministicPolicy(nn.Sequential(lin), len(a), -1.0, 1.0).eval()
    spec["policy"]["network"], tensors = network_description(module)
    write_artifact(dst, spec, tensors, export_program(module, obs_dim))
    return dst


# APF normalized action: linear attractor offset (3), two Gaussian offsets (6), weights (3), sigmas (2).
APF_FAR_CORNER = [1, 1, 1] + [0] * 6 + [1, -1, -1] + [0, 0]     # attractor 50 mm beyond the goal in x, y
APF_INTO_BLOCK = [0, 0, -1] + [0] * 6 + [1, -1, -1] + [0, 0]    # attractor 10 mm below the goal estimate


@pytest.mark.parametrize("case", ["workspace", "lead", "speed"])
def test_bounds_active_under_worst_case_actions(artifacts, tmp_path, case):
    """Constant actions that push each bound: the bound is reached, and never exceeded."""
    action = "tcp_vel" if case == "speed" else "apf"
    run, art = artifacts[action]
    kw = env_kwargs(OmegaConf.load(run / "config.yaml"))
    a = {"workspace": APF_FAR_CORNER, "lead": APF_INTO_BLOCK, "speed": [1.0, 1.0, 1.0]}[case]
    art = constant_artifact(art, tmp_path / "const", a)
    # Long enough to reach the bound (workspace face ~3.5 s, block top ~1.5 s, speed at once).
    task = dataclasses.replace(kw["task"], timeout={"workspace": 4.0, "lead": 2.5, "speed": 1.0}[case])
    robot = SimRobot(task, kw["gains"], seed=0)
    if case == "workspace":     # hole 40 mm off in x and y: the attractor lies 90 mm out, the box ends at 75
        robot.reset(hole_offset=(0.04, 0.04), estimate_error=(0.0, 0.0))
        goal_hat = robot.goal_hat
    else:                       # a goal estimate 30 mm beside the hole: the peg lands on the block's top
        robot.reset(hole_offset=(0.0, 0.0), estimate_error=(0.0, 0.0))
        goal_hat = robot.goal_hat + np.array([0.03, 0.0, 0.0])
    rt = PolicyRuntime(art, goal_hat, safety=robot.safety, workspace_origin=robot.nominal_hole_top)
    log = run_robot_episode(robot, rt, 100_000, done=lambda: robot.done)
    check_bounds(log, rt.limits)
    lim = rt.limits
    if case == "workspace":
        assert np.isclose(log["x_d"][:, 0].max(), lim.ws_high[0], atol=1e-12)
        assert np.isclose(log["x_d"][:, 1].max(), lim.ws_high[1], atol=1e-12)
        assert log["tip_pos"][-1, 0] > lim.ws_high[0] - 0.005       # the tip followed to the face
        # ... and beyond it by at most the damping feed-forward's offset D v_max / K (parl.deploy.robot).
        c = rt.spec["controller"]
        assert (log["tip_pos"][:, :2] - lim.ws_high[:2]).max() <= c["damping"][0] * lim.v_max / c["stiffness"][0] + 1e-3
    elif case == "lead":
        lead = np.linalg.norm(log["x_d"] - log["tip_pos"], axis=1)
        assert np.sum(np.isclose(lead, lim.l_max, rtol=0, atol=1e-9)) > 50   # pressing on the block
        top = robot.nominal_hole_top[2]
        assert abs(log["tip_pos"][-1, 2] - top) < 0.002 and robot.sim.observe_wrench()[2] > 5.0
    else:
        speed = np.linalg.norm(log["xdot_d"], axis=1)
        np.testing.assert_allclose(speed, lim.v_max, rtol=1e-12)     # (30, 30, 30) mm/s saturated every tick


# -- the runtime's contract ---------------------------------------------------------------------
def test_runtime_imports_without_torchrl_hydra_mujoco_gymnasium(artifacts):
    _, art = artifacts["apf"]
    code = r"""
import importlib.abc, json, sys
BLOCK = ("torchrl", "tensordict", "hydra", "omegaconf", "mujoco", "numba", "gymnasium")
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in BLOCK:
            raise ImportError("blocked: " + name)
sys.meta_path.insert(0, Block())
import numpy as np
from parl.deploy.robot import RobotState
from parl.deploy.runtime import PolicyRuntime
spec = json.load(open(sys.argv[1] + "/policy.json"))
top = np.array(spec["reference"]["sim_nominal_hole_top"])
goal = top - np.array([0.0, 0.0, spec["reference"]["goal_depth"]])
from parl.deploy.safety import simulation_cell
ws = spec["reference"]["workspace"]
rt = PolicyRuntime(sys.argv[1], goal, safety=simulation_cell(top + ws["low"], top + ws["high"]), workspace_origin=top)
x_d, xdot_d, K, D = rt.tick(RobotState(0.0, top + np.array([0.0, 0.0, 0.03]), np.zeros(3), np.zeros(6)))
print(json.dumps({"x_d": x_d.tolist(), "xdot_d": xdot_d.tolist(), "K": K}))
"""
    r = subprocess.run([sys.executable, "-c", code, str(art)], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-3000:]
    out = json.loads(r.stdout.strip().splitlines()[-1])
    spec = json.loads((art / "policy.json").read_text())
    top = np.array(spec["reference"]["sim_nominal_hole_top"])
    rt = PolicyRuntime(art, top - np.array([0.0, 0.0, 0.02]), safety=cell_of(art), workspace_origin=top)
    x_d, xdot_d, K, _ = rt.tick(RobotState(0.0, top + np.array([0.0, 0.0, 0.03]), np.zeros(3), np.zeros(6)))
    np.testing.assert_array_equal(out["x_d"], x_d)
    np.testing.assert_array_equal(out["xdot_d"], xdot_d)
    assert out["K"] is None and K is None


def test_runtime_refuses_bad_inputs(artifacts, tmp_path):
    _, art = artifacts["apf"]
    spec = json.loads((art / "policy.json").read_text())
    top = np.array(spec["reference"]["sim_nominal_hole_top"])
    goal = top - np.array([0.0, 0.0, 0.02])
    start = RobotState(0.0, top + np.array([0.0, 0.0, 0.03]), np.zeros(3), np.zeros(6))
    rt = PolicyRuntime(art, goal, safety=cell_of(art), workspace_origin=top)
    with pytest.raises(SafetyStop, match="outside the workspace"):
        rt.tick(RobotState(0.0, top + np.array([0.2, 0.0, 0.03]), np.zeros(3), np.zeros(6)))
    with pytest.raises(SafetyStop, match="tip_vel"):
        rt.tick(RobotState(0.0, start.tip_pos, np.array([np.nan, 0.0, 0.0]), np.zeros(6)))
    with pytest.raises(SafetyStop, match="wrench"):
        rt.tick(RobotState(0.0, start.tip_pos, np.zeros(3), np.zeros(3)))
    assert rt.ticks == 0                      # nothing was commanded
    with pytest.raises(ValueError, match="goal_hat"):
        PolicyRuntime(art, [0.0, 0.0], safety=cell_of(art))
    with pytest.raises(TypeError, match="safety"):
        PolicyRuntime(art, goal, safety=spec["reference"], workspace_origin=top)   # the policy's own: refused
    from test_deploy_trust import resign
    bad = tmp_path / "bad"
    shutil.copytree(art, bad)
    spec["interface"]["name"] = "tcp_vel"
    spec["interface"]["kwargs"] = {}
    resign(bad, spec)
    with pytest.raises(ValueError, match="observation keys"):
        PolicyRuntime(bad, goal, safety=cell_of(art), workspace_origin=top)
    spec["format"] = "something-else"
    resign(bad, spec)
    with pytest.raises(ValueError, match="format"):
        PolicyRuntime(bad, goal, safety=cell_of(art), workspace_origin=top)
    robot = SimRobot(steps_per_command=10)
    with pytest.raises(RuntimeError, match="episode is over"):
        robot.command(np.zeros(3), np.zeros(3))


# -- the target integration rule of the contract (policy.json reference.integration) ------------
def test_tick_contract_moves_the_equilibrium_continuously(artifacts, tmp_path):
    run, art = artifacts["apf"]
    kw = env_kwargs(OmegaConf.load(run / "config.yaml"))
    robot = SimRobot(kw["task"], kw["gains"], seed=1)
    robot.reset()
    rt = PolicyRuntime(art, robot.goal_hat, safety=robot.safety, workspace_origin=robot.nominal_hole_top)
    ref = rt.spec["reference"]
    assert rt.integration == robot.integration == "tick" and ref["applies"] == ["v_max", "l_max"]
    log = run_robot_episode(robot, rt, 300, done=lambda: robot.done)
    check_bounds(log, rt.limits)
    tr = robot.trajectory()
    n = len(log["time"]) * 10
    X, P = tr["x_d"][:n], tr["pos"][:n]
    step = np.linalg.norm(np.diff(X, axis=0), axis=1)
    assert np.count_nonzero(step > 0) > 0.9 * step.size          # it moves every tick, no 10 ms plateaus
    # the equilibrium ends each period at the commanded x_d
    np.testing.assert_allclose(X[9::10][: len(log["x_d"])], log["x_d"][: len(X[9::10])], rtol=0, atol=1e-12)
    # per tick at most v_max * 1 ms in every period where the lead bound did not bind
    lead = np.linalg.norm(log["x_d"] - log["tip_pos"], axis=1)
    for k in range(1, len(log["time"])):
        if lead[k] < 0.95 * rt.limits.l_max and lead[k - 1] < 0.95 * rt.limits.l_max:
            assert step[10 * k - 1:10 * k + 9].max() <= rt.limits.v_max * 1e-3 * (1 + 1e-6)
    # a robot that holds each command (the 'update' rule) is refused for a 'tick' policy
    other = SimRobot(kw["task"], kw["gains"], seed=1, integration="update")
    other.reset()
    with pytest.raises(ValueError, match="integration"):
        run_robot_episode(other, rt, 1)
    with pytest.raises(ValueError, match="integration"):
        SimRobot(kw["task"], kw["gains"], integration="per_tick")
    # an artifact that does not say which bounds apply or how the target integrates is refused
    from test_deploy_trust import resign
    old = tmp_path / "old"
    shutil.copytree(art, old)
    spec = json.loads((old / "policy.json").read_text())
    del spec["reference"]["applies"], spec["reference"]["integration"]
    resign(old, spec)
    with pytest.raises(ValueError, match="applies"):
        PolicyRuntime(old, robot.goal_hat, safety=robot.safety, workspace_origin=robot.nominal_hole_top)


def test_baseline_own_bounds_in_the_runtime(artifacts):
    """VICES (trained without v_max / l_max): the runtime's limits are then the cell's own
    (the owner's, never "no bound"), X is the intersection of the cell's and the policy's."""
    _, art = artifacts["vices"]
    ref = json.loads((art / "policy.json").read_text())["reference"]
    top = np.array(ref["sim_nominal_hole_top"])
    cell = cell_of(art)
    rt = PolicyRuntime(art, top - [0.0, 0.0, 0.02], safety=cell, workspace_origin=top)
    assert rt.spec["reference"]["applies"] == [] and rt.interface.reference_bounds == ()
    assert (rt.limits.v_max, rt.limits.l_max) == (cell.v_max, cell.l_max) and np.isfinite(cell.v_max)
    np.testing.assert_allclose(rt.limits.ws_low, top + ref["workspace"]["low"], rtol=0, atol=1e-12)
    p = top + [0.0, 0.0, 0.01]
    assert rt.limits.violations(p + [0.01, 0, 0], [0.2, 0.0, 0.0], p) == []       # fast, ahead: within the cell's
    assert rt.limits.violations(p + [0.01, 0, 0], [0.3, 0.0, 0.0], p)             # beyond the cell's v_max: not
    assert rt.limits.violations(p + [1.0, 0, 0], [0.0, 0.0, 0.0], p)              # outside X: not


def test_lead_check_allows_what_the_workspace_projection_adds():
    """The reference clamps x_d to the lead ball, then projects it into the workspace box. With the
    tip outside the box by d_out, the projected x_d may lie up to l_max + d_out from the tip (the
    projection is non-expansive): SafetyLimits must accept that and still refuse anything beyond.
    (A PA-RL transfer trial was stopped at ||x_d - p|| = l_max + 1.2 um with the tip just outside a face.)"""
    from parl.deploy.robot import SafetyLimits
    lim = SafetyLimits(v_max=0.03, l_max=0.01, ws_low=np.zeros(3), ws_high=np.ones(3))
    inside = np.array([0.5, 0.5, 0.5])
    assert lim.violations(inside + [0.01 - 1e-7, 0, 0], np.zeros(3), inside) == []
    assert lim.violations(inside + [0.01 + 1e-7, 0, 0], np.zeros(3), inside)        # tip inside: l_max
    out = np.array([1.0005, 0.5, 0.5])                                               # 0.5 mm outside x = 1
    x_d = np.array([1.0, 0.5 + np.sqrt((0.0105 - 1e-7) ** 2 - 0.0005 ** 2), 0.5])  # in the box
    assert lim.violations(x_d, np.zeros(3), out) == []
    x_far = np.array([1.0, 0.5 + np.sqrt((0.0105 + 1e-6) ** 2 - 0.0005 ** 2), 0.5])
    assert any("tip outside the workspace" in v for v in lim.violations(x_far, np.zeros(3), out))
