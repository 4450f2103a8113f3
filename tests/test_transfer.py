"""python -m parl.replay.transfer on a real smoke-run artifact (reduced: two conditions, centre
start only), and the perturbation wrappers; the ablation presets compose with the paper's sweeps."""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from parl.config import env_kwargs, validate
from parl.replay import transfer
from parl.deploy.robot import RobotState

ROOT = Path(__file__).resolve().parents[1]


def _compose(*overrides, hydra=False):
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        return compose("config", overrides=list(overrides), return_hydra_config=hydra)


def test_transfer_on_smoke_run(tmp_path):
    from parl.training.loop import train
    cfg = _compose("action=apf", "experiment=smoke")
    validate(cfg)
    run = tmp_path / "run"
    run.mkdir()
    (run / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))
    train(cfg, run)
    out = tmp_path / "transfer"
    assert transfer.main([str(run), "--conditions", "nominal,friction_0.5", "--grid", "1", "--out", str(out)]) == 0
    with open(out / "trials.csv") as f:
        r = csv.DictReader(f)
        assert r.fieldnames == transfer.TRIAL_COLUMNS
        rows = list(r)
    assert [x["condition"] for x in rows] == ["nominal", "friction_0.5"]
    assert all(x["seed"] == "12345" and x["start_dx_mm"] == "0.0" for x in rows)
    for x in rows:
        assert x["success"] in ("0", "1") and float(x["final_distance"]) > 0 and float(x["peak_force"]) >= 0
        assert 0 < float(x["sim_time"]) <= cfg.env.task.timeout + 1e-9
    with open(out / "summary.csv") as f:
        r = csv.DictReader(f)
        assert r.fieldnames == ["condition", "trials", "success_rate", "final_distance_mm", "peak_force",
                                "completion_time"]
        assert [x["trials"] for x in r] == ["1", "1"]
    md = (out / "summary.md").read_text()
    assert "| nominal | 1 |" in md and "| friction_0.5 | 1 |" in md
    assert (out / "export_best" / "policy.pt2").is_file()
    assert transfer.main([str(run), "--conditions", "bogus"]) == 2
    # --artifact: the exported policy alone (and the run's config.yaml) give the same trials
    again = tmp_path / "from_artifact"
    (run / "best.pt").rename(tmp_path / "best.pt")   # no checkpoint is read
    assert transfer.main([str(run), "--artifact", str(out / "export_best"), "--conditions", "nominal,friction_0.5",
                          "--grid", "1", "--out", str(again)]) == 0
    with open(again / "trials.csv") as f:
        assert [{k: v for k, v in x.items()} for x in csv.DictReader(f)] == rows
    assert transfer.main([str(run), "--artifact", str(tmp_path / "nothing"), "--out", str(again)]) == 2


def test_summary_is_the_evaluation_aggregate():
    """transfer.summarize and the evaluation's metrics.aggregate are one rule: the same numbers
    for the same trials (failures with NaN completion time included)."""
    from parl.evaluation.registry import aggregate

    rows = [{"condition": c, "success": s, "final_distance": d, "peak_force": f, "peak_force_true": f / 2,
             "completion_time": t}
            for c, s, d, f, t in [("a", 1, 0.001, 4.0, 3.5), ("a", 0, 0.02, 9.0, float("nan")),
                                  ("a", 1, 0.002, 5.0, 6.0), ("b", 0, 0.03, 2.0, float("nan"))]]
    summary = transfer.summarize(rows, ["a", "b"])
    for s in summary:
        agg = aggregate(r for r in rows if r["condition"] == s["condition"])
        assert s["trials"] == agg["n_episodes"] and s["success_rate"] == agg["success_rate"]
        assert s["final_distance_mm"] == 1000 * agg["final_distance"] and s["peak_force"] == agg["peak_force"]
        np.testing.assert_equal(s["completion_time"], agg["completion_time"])
    assert summary[0]["success_rate"] == 2 / 3 and summary[0]["completion_time"] == 4.75
    assert summary[1]["trials"] == 1 and np.isnan(summary[1]["completion_time"])


def test_conditions_and_wrappers():
    assert len(transfer.grid_offsets(3, 50.0)) == 9 and transfer.grid_offsets(1, 50.0) == [(0.0, 0.0)]
    p = transfer.perturbations_of("all")
    assert p == {"friction": 1.5, "ft_bias": 0.5, "latency_ticks": 1, "tilt_deg": 1.0, "robot": "sim",
                 "limits": "simulation"}
    nominal = {"friction": 1.0, "ft_bias": 0.0, "latency_ticks": 0, "tilt_deg": 0.0, "robot": "sim",
               "limits": "simulation"}
    assert transfer.perturbations_of("nominal") == nominal
    assert transfer.perturbations_of("cell_limits") == {**nominal, "limits": "cell"}
    # the other robot, unperturbed; and the same with its joint friction removed
    assert transfer.perturbations_of("franky_fr3") == {**nominal, "robot": "franky_fr3", "joint_friction": 1.0}
    assert transfer.perturbations_of("franky_fr3_frictionless") == {**nominal, "robot": "franky_fr3",
                                                                    "joint_friction": 0.0}

    class Fake:
        def __init__(self):
            self.sent = []

        def read_state(self):
            return RobotState(0.0, np.array([1.0, 2.0, 3.0]), np.zeros(3), np.zeros(6))

        def command(self, x_d, xdot_d, stiffness=None, damping=None):
            self.sent.append(np.asarray(x_d))

    f = Fake()
    lat = transfer.LatentRobot(transfer.BiasedRobot(f, [0.5] * 3 + [0.0] * 3), 1)
    s = lat.read_state()
    np.testing.assert_array_equal(s.wrench, [0.5, 0.5, 0.5, 0, 0, 0])
    lat.command(np.array([9.0, 9.0, 9.0]), np.zeros(3))
    lat.command(np.array([8.0, 8.0, 8.0]), np.zeros(3))
    np.testing.assert_array_equal(f.sent[0], [1.0, 2.0, 3.0])   # first tick: the reset equilibrium
    np.testing.assert_array_equal(f.sent[1], [9.0, 9.0, 9.0])   # then each command one tick late


def test_the_cells_limits_slow_vices_on_parls_panda():
    """cell_limits: the committed VICES seed 0 policy (trained without a speed bound, ~20 cm/s in
    free space) under the FR3 cell's 5 cm/s and 15 mm lead, on parl's own Panda: from the (-50,
    -50) mm start it lands slower, so with less force, and takes longer (measured: 75 N in 2.7 s
    nominal, 20 N in 4.4 s). The nominal trial runs under the simulated cell's limits, which do
    not bind."""
    from parl.config.upgrade import upgrade_config

    run = ROOT / "docs/results/confirmatory/runs/vices_s0"
    cfg = upgrade_config(OmegaConf.load(run / "config.yaml"))
    kw = env_kwargs(cfg)
    nominal, slow = (transfer._job((str(run / "export_selected"), kw["task"], kw["gains"], c, 0, (-50.0, -50.0),
                                    12345, False)) for c in ("nominal", "cell_limits"))
    assert nominal["success"] == slow["success"] == 1
    assert slow["peak_force"] < 0.5 * nominal["peak_force"], (nominal, slow)
    assert slow["completion_time"] > nominal["completion_time"] + 1.0, (nominal, slow)


def test_perturbed_sim_friction_and_tilt():
    from parl.deploy.sim_robot import SimRobot
    r = SimRobot(seed=0)
    f0 = r.sim.m.geom_friction.copy()
    transfer.perturb_sim(r, {"friction": 0.5, "tilt_deg": 1.0})
    r.reset(hole_offset=np.zeros(2))
    m = r.sim.m
    changed = np.any(m.geom_friction != f0, axis=1)
    assert changed[m.geom("peg").id] and changed.sum() > 10
    np.testing.assert_allclose(m.geom_friction[changed], 0.5 * f0[changed])
    q = r.sim.d.mocap_quat[m.body("hole").mocapid[0]]
    assert np.isclose(2 * np.degrees(np.arccos(q[0])), 1.0) and np.isclose(q[1], np.sin(np.radians(0.5)))


@pytest.mark.parametrize("name, key, values", [
    ("ablation_num_gaussians", "action.num_gaussians", "0,1,2,4"),
    ("ablation_decision_period", "action.decision_period", "0.5,1.0,2.0,4.0"),
    ("ablation_no_ft", "seed", "0,1,2"),
])
def test_ablation_presets_compose(name, key, values):
    cfg = _compose(f"experiment={name}", hydra=True)
    assert dict(cfg.hydra.sweeper.params) == {key: values}
    assert cfg.action.name == "apf"
    for v in values.split(","):   # every sweep point is a valid run config (interface built, validated)
        c = _compose(f"experiment={name}", f"{key}={v}")
        validate(c)
        if key.startswith("action."):
            assert float(OmegaConf.select(c, key)) == float(v)
    if name == "ablation_no_ft":
        from parl.envs.factory import make_env
        kw = env_kwargs(_compose(f"experiment={name}"))
        assert "wrench" not in make_env(**kw).base_env.interface.obs_keys
        full = make_env(**env_kwargs(_compose())).observation_spec["observation"].shape[-1]
        assert make_env(**kw).observation_spec["observation"].shape[-1] == full - 6
