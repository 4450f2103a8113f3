"""Scripted sanity policies solve the task on the 3x3 hole-offset grid without estimation error.

Task: Table I defaults with goal_estimate_std = 0, i.e. randomization and the per-observation
goal/F-T noise stay ON (frozen_noise=False); only the goal estimate is exact. The hole offsets are
set per episode by the grid.
"""
from __future__ import annotations

import re

import numpy as np
import pytest

from parl.replay import scripted
from parl.replay.scripted import (GRID_MM, SCRIPTED, EpisodeResult, ScriptedTCPVel, format_table, main, make_policy,
                                  register, run_grid)


def test_scripted_apf_grid_via_cli(capsys):
    assert main(["--policy", "apf", "--estimate-error-std", "0", "--trials", "1"]) == 0
    out = capsys.readouterr().out
    assert "task=peg_in_hole policy=apf" in out and "noise=on" in out
    assert "expected: about 9/9, the episodes whose goal-estimate error is within the 1.8 mm radial clearance" in out
    rows = [ln for ln in out.splitlines() if re.match(r"^\s+-?\d+\s+\d+/\d+", ln)]
    assert len(rows) == 3 and all(ln.split()[1:] == ["1/1"] * 3 for ln in rows), out
    assert "success rate: 9/9 = 1.000" in out


def test_scripted_tcp_vel_grid():
    res = run_grid("tcp_vel", estimate_error_std=0.0, trials=1, seed=0)
    assert len(res) == 9
    assert {r.hole_offset_mm for r in res} == {(x, y) for x in GRID_MM for y in GRID_MM}
    failed = [(r.hole_offset_mm, round(r.final_distance_mm, 1)) for r in res if not r.success]
    assert not failed, failed
    for r in res:
        assert r.estimate_error_mm == (0.0, 0.0) and not r.sim_error
        # success needs the 2 s hold inside the timeout
        assert r.success_time is not None and 2.0 <= r.success_time < 20.0


def test_policy_actions_are_the_hand_set_parameters():
    """The APF policy's normalized action decodes to: linear attractor at the waypoint, Gaussians off;
    the TCP-Vel one to a velocity of norm <= v_max pointing at the target."""
    import torch
    from tensordict import TensorDict

    from parl.envs.factory import make_env

    env = make_env("apf", seed=0)
    pol = make_policy("apf")
    env.reset()
    pol.reset(env)
    itf = env.base_env.interface
    td = TensorDict(goal_rel=torch.tensor([0.4, -0.2, -1.0]))    # 20 mm / -10 mm lateral: approach phase
    a = pol(td)
    assert a.dtype == torch.float32 and a.shape == (14,) and bool((a.abs() <= 1).all())
    p = itf.decoder.decode(a.double().numpy())
    np.testing.assert_allclose(p.offsets[0], [0.0, 0.0, 0.025], atol=1e-8)
    np.testing.assert_array_equal(p.weights[1:], 0.0)
    assert p.weights[0] == pytest.approx(0.5, rel=1e-6)
    td = TensorDict(goal_rel=torch.tensor([0.01, 0.0, -1.0]))     # 0.5 mm lateral: descend to the goal
    p = itf.decoder.decode(pol(td).double().numpy())
    np.testing.assert_allclose(p.offsets[0], 0.0, atol=1e-8)
    env.close()

    env = make_env("tcp_vel", seed=0)
    pol = make_policy("tcp_vel_direct")
    env.reset()
    pol.reset(env)
    v = env.base_env.interface.decode(pol(TensorDict(goal_rel=torch.tensor([1.0, 0.0, -1.0]))).double().numpy())
    assert np.linalg.norm(v) == pytest.approx(0.03, rel=1e-6)
    np.testing.assert_allclose(v / np.linalg.norm(v), np.array([1.0, 0.0, -1.0]) / np.sqrt(2), atol=1e-6)
    v = env.base_env.interface.decode(pol(TensorDict(goal_rel=torch.tensor([0.01, 0.0, 0.0]))).double().numpy())
    np.testing.assert_allclose(v, [6.0 * 0.0005, 0.0, 0.0], rtol=1e-6, atol=1e-9)   # k * 0.5 mm, unsaturated
    env.close()


def test_format_table_and_arguments():
    mk = lambda x, y, ok: EpisodeResult((x, y), 0, (0.0, 0.0), ok, 5.0 if ok else None, 20.0, 1.0, 3, False)
    res = [mk(x, y, not (x == 50.0 and y == -50.0)) for x in GRID_MM for y in GRID_MM]
    t = format_table(res)
    assert "success rate: 8/9 = 0.889" in t
    assert t.splitlines()[3].split() == ["-50", "1/1", "1/1", "0/1"]   # row y = -50, column x = +50 failed
    with pytest.raises(ValueError, match="policy"):
        make_policy("nope")
    with pytest.raises(ValueError, match="estimate_error_std"):
        run_grid("apf", estimate_error_std=-1.0)
    with pytest.raises(ValueError, match="frozen_noise"):
        run_grid("apf", estimate_error_std=0.0015, frozen_noise=True)


def test_scripted_tcp_pose_increments_and_episode():
    """TCP-Pose's scripted policy: an increment T * sat_0.03(6 (target - tip)) within +-2 mm; one
    centred episode succeeds, the motion metrics are reported and its target moves by at most
    its own 2 mm / 16 per tick (no v_max / l_max: the paper's bounds for TCP-Pose)."""
    import torch
    from tensordict import TensorDict

    from parl.envs.factory import make_env

    env = make_env("tcp_pose", seed=0)
    pol = make_policy("tcp_pose")
    env.reset()
    pol.reset(env)
    itf = env.base_env.interface
    d = itf.decode(pol(TensorDict(goal_rel=torch.tensor([1.0, 0.0, -1.0]))).double().numpy())  # far: saturated
    assert np.linalg.norm(d) == pytest.approx(0.016 * 0.03, rel=1e-6) and np.all(np.abs(d) <= 0.002)
    d = itf.decode(pol(TensorDict(goal_rel=torch.tensor([0.01, 0.0, 0.0]))).double().numpy())  # 0.5 mm, descending
    np.testing.assert_allclose(d, [0.016 * 6.0 * 0.0005, 0.0, 0.0], rtol=1e-5, atol=1e-10)
    env.close()
    (r,) = run_grid("tcp_pose", estimate_error_std=0.0, trials=1, seed=0, grid_mm=(0.0,))
    assert r.success and not r.sim_error
    assert r.peak_force > 0 and r.torque_variation > 0 and r.rms_acceleration > 0
    assert 0 < r.max_target_step_mm <= 2.0 / 16 * np.sqrt(3) + 1e-9
    t = format_table([r], grid_mm=(0.0,))
    assert "means: final distance" in t and "D_tau" in t and "A_RMS" in t
    with pytest.raises(ValueError, match="reference_bounds"):
        run_grid("tcp_pose", reference_bounds="apf")


def test_the_cli_takes_a_task_from_conf():
    """--task: conf/task/<name>.yaml with the CLI's noise; the clearance line follows the task's
    geometry (none for a task without one), and the task's own metrics are averaged."""
    from parl.replay.scripted import task_for_cli, task_names
    from parl.tasks.peg_in_hole import TaskConfig
    from parl.tasks.surface_following.rules import SurfaceFollowingConfig

    assert {"peg_in_hole", "peg_in_hole_tight", "surface_following"} <= set(task_names())
    # peg_in_hole's preset is the config run_grid builds without a task
    assert task_for_cli("peg_in_hole", 0.0015, False) == (TaskConfig(goal_estimate_std=0.0015), pytest.approx(1.8), ())
    tight, clearance, _ = task_for_cli("peg_in_hole_tight", 0.0, True)
    assert isinstance(tight, TaskConfig) and clearance == pytest.approx(0.25) and tight.frozen_noise
    sf, clearance, metrics = task_for_cli("surface_following", 0.0, True)
    assert sf == SurfaceFollowingConfig(goal_estimate_std=0.0, frozen_noise=True) and clearance is None
    assert metrics == ("path_progress", "band_path_fraction", "band_time_fraction")
    mk = lambda ok, prog: EpisodeResult((0.0, 0.0), 0, (0.0, 0.0), ok, 5.0 if ok else None, 20.0, 1.0, 3, False,
                                        metrics={"path_progress": prog})
    t = format_table([mk(True, 1.0), mk(False, 0.5)], grid_mm=(0.0,), task_metrics=("path_progress",))
    assert "task metrics (means): path_progress 0.750" in t and "expected" not in t
    assert "cell (0,0) err (+0.00,+0.00) mm" in t


def test_the_cli_refuses_bad_input_in_one_line(capsys):
    assert main(["--task", "surface_following", "--estimate-error-std", "0.001", "--frozen-noise"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("parl.replay.scripted: frozen_noise") and "Traceback" not in err
    with pytest.raises(SystemExit) as e:
        main(["--task", "nope"])
    assert e.value.code == 2 and "invalid choice: 'nope'" in capsys.readouterr().err


def test_an_unknown_policy_names_the_registered_ones():
    with pytest.raises(ValueError, match=r"^policy='nope': unknown scripted policy; allowed: apf, apf_direct, "
                                         r"apf_hover, tcp_pose, tcp_pose_full, tcp_vel, tcp_vel_direct, tcp_vel_force$"):
        make_policy("nope")
    assert list(SCRIPTED) == ["apf", "tcp_vel", "tcp_pose", "tcp_pose_full", "apf_direct", "tcp_vel_direct",
                              "apf_hover", "tcp_vel_force"]
    # the variants are their base laws with other defaults
    assert make_policy("tcp_pose_full").speed == float("inf") and make_policy("tcp_pose").speed == 0.03
    assert make_policy("apf_direct").approach_height == 0.0 == make_policy("tcp_vel_direct").approach_height
    assert make_policy("apf_hover").approach_height == 0.015 and make_policy("apf").approach_height == 0.025


@pytest.fixture
def extra_policy():
    """A scripted policy registered from outside parl.replay.scripted (here, this test module)."""
    @register("slow_tcp_vel")
    class SlowTCPVel(ScriptedTCPVel):
        def __init__(self, **kw):
            super().__init__(gain=3.0, **kw)

    yield SlowTCPVel
    del SCRIPTED["slow_tcp_vel"]


def test_a_policy_registered_from_outside_is_made_run_and_offered(extra_policy, capsys):
    pol = make_policy("slow_tcp_vel")
    assert type(pol) is extra_policy and pol.gain == 3.0
    with pytest.raises(ValueError, match=r"allowed: apf, .*slow_tcp_vel"):
        make_policy("nope")
    (r,) = run_grid("slow_tcp_vel", estimate_error_std=0.0, trials=1, seed=0, grid_mm=(0.0,))
    assert r.success and not r.sim_error
    # the CLI offers it: the name passes argparse, the run is refused on the noise flags only
    assert main(["--policy", "slow_tcp_vel", "--estimate-error-std", "0.001", "--frozen-noise"]) == 2
    assert capsys.readouterr().err.startswith("parl.replay.scripted: frozen_noise")
    # one name, one class; only ScriptedPolicy subclasses
    with pytest.raises(ValueError, match=r"^policy='slow_tcp_vel': already registered for"):
        register("slow_tcp_vel")(type("Other", (ScriptedTCPVel,), {}))
    with pytest.raises(TypeError, match=r"register\('plain'\): .* is not a subclass of parl.replay.scripted.ScriptedPolicy"):
        register("plain")(type("Plain", (), {}))
    assert "plain" not in SCRIPTED and scripted.SCRIPTED is SCRIPTED


def test_a_name_not_registered_is_not_offered(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--policy", "slow_tcp_vel"])
    assert e.value.code == 2 and "invalid choice: 'slow_tcp_vel'" in capsys.readouterr().err
