"""Held-out evaluation (parl.replay.heldout) and the phase segmentation (peg-in-hole's,
parl.tasks.peg_in_hole.phases, measured by parl.evaluation.phases):
the held-out seeds never meet a training-time evaluation's, the picks follow their rules, and the
phases of a scripted trajectory with known contact times come out where they were put."""
import json
import subprocess
import sys

import numpy as np
import pytest
from hydra import compose, initialize_config_dir

from parl.replay import heldout as H
from parl.evaluation.phases import PHASE_METRICS, phase_metrics, success_by_time_limit
from parl.evaluation.readings import READING_COLUMNS
from parl.paths import CONF_DIR
from parl.tasks.peg_in_hole.phases import phase_bounds

ACTIONS = ("apf", "tcp_vel", "tcp_pose", "vices")


def compose_cfg(*overrides):
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base=None):
        return compose(config_name="config", overrides=list(overrides))


@pytest.mark.parametrize("action", ACTIONS)
def test_heldout_seeds_are_disjoint_from_training_time_seeds(action):
    cfg = compose_cfg("experiment=confirmatory", f"action={action}", "seed=9")
    used = H.training_time_seeds(cfg)
    assert len(used["eval"]) == 27 and used["train"] == range(9, 10)
    held = H.seed_range(H.HELDOUT_SEED, 9 * H.HELDOUT_TRIALS)
    H.check_disjoint(held, used)   # no overlap: does not raise
    assert not set(held) & (set(used["eval"]) | set(used["train"]))


def test_overlapping_heldout_seeds_are_refused():
    cfg = compose_cfg("experiment=confirmatory")
    with pytest.raises(H.HeldoutError, match="overlap the eval seeds"):
        H.check_disjoint(H.seed_range(12345 + 20, 45), H.training_time_seeds(cfg))


def test_heldout_episodes_draw_other_estimate_errors_than_the_evaluation():
    """The draws themselves differ: no held-out episode repeats a training-time evaluation
    episode's estimate error (what the policy's goal observation is off by)."""
    from parl.tasks.peg_in_hole.task import PegInHoleSim

    sim = PegInHoleSim()

    def draws(seeds):
        out = []
        for s in seeds:
            sim.seed(s)
            sim.reset(np.zeros(2), None)
            out.append((sim.goal_hat - sim.goal)[:2].copy())
        return np.array(out)

    ev, held = draws(range(12345, 12345 + 27)), draws(H.seed_range(H.HELDOUT_SEED, 45))
    dist = np.linalg.norm(ev[:, None, :] - held[None, :, :], axis=-1)
    assert dist.min() > 1e-9


def evals_table(rates_and_distances):
    rows = []
    for step, (rate, dist) in rates_and_distances.items():
        n_ok = int(round(rate * 4))
        rows += [{"physics_step": step, "success": int(i < n_ok), "final_distance": dist} for i in range(4)]
    return H.evaluations(rows)


def test_picks_follow_their_rules():
    ev = evals_table({0: (0.0, 0.03), 10: (1.0, 0.004), 20: (0.75, 0.002), 30: (1.0, 0.003), 40: (0.5, 0.01)})
    assert H.picks(ev) == {"selected": 30, "earliest": 10, "last": 40}
    free = H.selection_free(ev, last_n=2)
    assert free == {"last_success": 0.5, "last_n": 2, "last_n_mean_success": 0.75}


def test_exact_tie_keeps_the_earlier_checkpoint():
    ev = evals_table({0: (1.0, 0.003), 10: (1.0, 0.003)})
    assert H.picks(ev)["selected"] == 0


def scripted_trajectory():
    """3 s at 1 kHz: free descent at 20 mm/s, touch at tick 1000 (a 12 N spike 20 ms later, a
    30 N one 100 ms later), sliding on the surface to tick 2000, then in the hole."""
    n, dt = 3000, 0.001
    t = np.arange(n) * dt
    hole_top = np.array([0.01, -0.02, 0.20])
    pos = np.zeros((n, 3))
    pos[:, :2] = hole_top[:2] + np.array([0.030, 0.0])
    pos[:1000, 2] = hole_top[2] + 0.020 - 0.020 * t[:1000]       # descends at 20 mm/s
    pos[1000:2000, 2] = hole_top[2] - 0.0002                      # 0.2 mm penetration while sliding
    pos[1000:2000, 0] = hole_top[0] + np.linspace(0.030, 0.0015, 1000)
    pos[2000:, :2] = hole_top[:2] + np.array([0.0015, 0.0])
    pos[2000:, 2] = hole_top[2] - 0.0011 - 0.01 * (t[2000:] - t[2000])
    vel = np.gradient(pos, dt, axis=0)
    vel[:1000] = [0.0, 0.0, -0.020]
    force_true = np.zeros((n, 3))
    force_true[1000:, 2] = 5.0
    force_true[1020, 2], force_true[1100, 2] = 12.0, 30.0
    contact_force = np.linalg.norm(force_true, axis=1)
    force_true[:20, 0] = 3.0   # the tool's inertia as the descent starts: the F/T reads it, no contact
    force = force_true + 0.1   # the noisy reading (below the touch threshold in free space)
    tau = np.zeros((n, 7))
    return {"t": t, "pos": pos, "vel": vel, "force": force, "force_true": force_true, "tau": tau,
            "contact_force": contact_force}, hole_top


def test_phases_of_a_scripted_trajectory_with_known_contact_times():
    traj, hole_top = scripted_trajectory()
    b = phase_bounds(traj, hole_top, lateral_tol=0.0028)
    assert b.events == {"touch": 1000, "entry": 2000}   # the 0.2 mm penetration while sliding is no entry
    m = phase_metrics(traj, b)
    assert m["touch_time"] == pytest.approx(1.0) and m["entry_time"] == pytest.approx(2.0)
    assert (m["approach_duration"], m["contact_duration"], m["insertion_duration"]) == pytest.approx((1.0, 1.0, 1.0))
    assert m["touch_speed"] == pytest.approx(0.020)
    # peak force: the norm of the measured 3-vector; the 30 N spike lies past the 50 ms window
    assert m["first_contact_peak_force"] == pytest.approx(np.linalg.norm([0.1, 0.1, 12.1]))
    assert m["contact_peak_force"] == pytest.approx(np.linalg.norm([0.1, 0.1, 30.1]))
    assert m["approach_peak_force"] == pytest.approx(np.linalg.norm([3.1, 0.1, 0.1]))   # the inertial reading
    assert m["approach_path_length"] == pytest.approx(0.020 * 0.999, rel=1e-6)
    # heldout.csv's columns, in the order the committed held-out runs have them
    assert list(m) == [f"{p}_{k}" for p in ("approach", "contact", "insertion") for k in PHASE_METRICS] + [
        "touch_time", "entry_time", "touch_speed", "first_contact_peak_force", "touch_vertical_speed",
        "touch_horizontal_speed"]
    assert (m["touch_vertical_speed"], m["touch_horizontal_speed"]) == pytest.approx((0.020, 0.0))


def test_the_task_places_its_phases_around_the_episode_goal():
    """PegInHoleTask.phase_bounds: the hole top goal_depth above the episode's goal, the success
    lateral tolerance; a task without phases (the protocol's default) gives None."""
    from parl.tasks.base import Task
    from parl.tasks.peg_in_hole.task import PegInHoleTask

    traj, hole_top = scripted_trajectory()
    task = PegInHoleTask()
    b = task.phase_bounds({**traj, "goal": hole_top - np.array([0.0, 0.0, task.cfg.goal_depth])})
    assert b == phase_bounds(traj, hole_top, task.cfg.success_lateral_tol) and tuple(b.phases) == tuple(task.phases)
    assert Task.phase_bounds(task, traj) is None


def test_an_episode_that_never_touches_is_all_approach():
    traj, hole_top = scripted_trajectory()
    traj["force_true"][:] = 0.0
    traj["contact_force"][:] = 0.0
    traj["pos"][:, 2] = hole_top[2] + 0.01
    m = phase_metrics(traj, phase_bounds(traj, hole_top, lateral_tol=0.0028))
    assert m["approach_duration"] == pytest.approx(3.0)
    assert m["contact_duration"] == 0.0 and np.isnan(m["contact_peak_force"])
    assert np.isnan(m["touch_speed"]) and np.isnan(m["entry_time"])


def test_success_by_time_limit():
    ok = np.array([1, 1, 0, 1], dtype=bool)
    ct = np.array([4.0, 12.0, np.nan, 19.9])
    assert success_by_time_limit(ok, ct, (5.0, 12.0, 20.0)) == {5.0: 0.25, 12.0: 0.5, 20.0: 0.75}


@pytest.mark.long   # ~36 s: the CLI end to end (make test-long, CI); the seed, pick and phase rules are unit-tested above
def test_heldout_cli_on_a_smoke_run(tmp_path):
    run = tmp_path / "run"
    train = [sys.executable, "-m", "parl.main", "experiment=smoke", "action=apf", f"hydra.run.dir={run}"]
    subprocess.run(train, check=True, capture_output=True, timeout=300)
    assert sorted(p.name for p in (run / "candidates").iterdir())   # at least the first evaluation
    r = subprocess.run([sys.executable, "-m", "parl.replay.heldout", str(run), "--trials", "2"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    out = json.loads((run / "heldout.json").read_text())
    assert out["protocol"]["seed_first"] == H.HELDOUT_SEED and out["protocol"]["trials"] == 2
    assert out["protocol"]["touch"] == H.TOUCH_SOURCE and out["protocol"]["phase_columns"] == H.PHASE_COLUMNS_VERSION
    from parl.tasks.peg_in_hole.task import PegInHoleTask
    assert out["protocol"]["task"] == "peg_in_hole" and out["protocol"]["phases"] == PegInHoleTask.phases
    assert "not_exported" not in out
    assert set(out["picks"]) == set(H.PICKS)
    lines = (run / "heldout.csv").read_text().splitlines()
    assert len(lines) == 1 + 3 * 2   # header + 3 picks x 2 episodes (1 grid cell x 2 trials)
    for pick in ("selected", "last"):
        assert (run / f"export_{pick}" / "policy.pt2").is_file()
        assert (run / f"export_{pick}" / "policy.json").is_file()
    again = subprocess.run([sys.executable, "-m", "parl.replay.heldout", str(run)],
                           capture_output=True, text=True, timeout=120)
    assert again.returncode == 0 and "skipped" in again.stdout
    assert "exports refreshed" not in again.stdout and "phases added" not in again.stdout
    # what an older parl wrote (no task fields, an export without today's files) is brought up to date
    (run / "export_last" / "policy.json").unlink()
    h = json.loads((run / "heldout.json").read_text())
    for k in ("task", "phases"):
        del h["protocol"][k]
    (run / "heldout.json").write_text(json.dumps(h))
    old = subprocess.run([sys.executable, "-m", "parl.replay.heldout", str(run)],
                         capture_output=True, text=True, timeout=300)
    assert old.returncode == 0, old.stderr
    assert "heldout.json: the task and its phases added" in old.stdout and "exports refreshed: last\n" in old.stdout
    assert json.loads((run / "heldout.json").read_text()) == out
    assert (run / "export_last" / "policy.json").is_file()


def test_a_heldout_json_without_the_task_gets_it_from_the_config(tmp_path):
    """refresh_protocol: the task and its phases follow from config.yaml, not from the episodes, so
    an evaluation written before parl recorded them is completed in place, once, the rest kept."""
    from parl.tasks.surface_following.task import SurfaceFollowingTask

    (tmp_path / "config.yaml").write_text("seed: 0\nenv:\n  task:\n    name: surface_following\n")
    f = tmp_path / "heldout.json"
    f.write_text(json.dumps({"protocol": {"trials": 5, "touch": H.TOUCH_SOURCE}, "picks": {"selected": {}}}))
    assert H.refresh_protocol(tmp_path) is True
    h = json.loads(f.read_text())
    assert h["protocol"] == {"trials": 5, "touch": H.TOUCH_SOURCE, "task": "surface_following",
                             "phases": SurfaceFollowingTask.phases}
    assert h["picks"] == {"selected": {}}
    assert H.refresh_protocol(tmp_path) is False and json.loads(f.read_text()) == h


def test_surface_following_phases_around_its_touch():
    """SurfaceFollowingTask.phase_bounds: approach until the touch, following after it; a probe that
    never touches is all approach."""
    from parl.tasks.surface_following.task import SurfaceFollowingTask

    traj, _ = scripted_trajectory()
    b = SurfaceFollowingTask().phase_bounds(traj)
    assert b.events == {"touch": 1000} and tuple(b.phases) == tuple(SurfaceFollowingTask.phases)
    assert b.phases == {"approach": slice(0, 1000), "following": slice(1000, 3000)}
    m = phase_metrics(traj, b)
    assert (m["approach_duration"], m["following_duration"]) == pytest.approx((1.0, 2.0))
    assert m["touch_speed"] == pytest.approx(0.020)
    never = SurfaceFollowingTask().phase_bounds({**traj, "contact_force": np.zeros(3000)})
    assert never.events == {"touch": None} and never.phases["approach"] == slice(0, 3000)
    assert never.phases["following"] == slice(3000, 3000)


def test_an_evaluation_older_than_the_contact_channel_is_stale(tmp_path):
    """heldout.json without the touch source (F/T touches) or unreadable: the CLI evaluates again."""
    assert H.stale(tmp_path) == ""   # none yet: nothing to redo
    f = tmp_path / "heldout.json"
    f.write_text(json.dumps({"protocol": {"grid_mm": [0], "trials": 5}}))
    assert "F/T" in H.stale(tmp_path)
    f.write_text(json.dumps({"protocol": {"grid_mm": [0], "trials": 5, "touch": H.TOUCH_SOURCE}}))
    assert "touch velocity's vertical and horizontal parts" in H.stale(tmp_path)
    f.write_text(json.dumps({"protocol": {"grid_mm": [0], "trials": 5, "touch": H.TOUCH_SOURCE,
                                          "phase_columns": H.PHASE_COLUMNS_VERSION}}))
    assert H.stale(tmp_path) == ""
    f.write_text("{not json")
    assert H.stale(tmp_path).startswith("unreadable")


# -- re-evaluation from a committed run record (no checkpoint) -----------------------------------
CONFIRMATORY = H.Path(__file__).resolve().parents[1] / "docs" / "results" / "confirmatory" / "runs"


same_value = H.same_cell   # CSV cells equal as text, or as numbers to 1e-12 (NaN equals NaN)


def test_a_committed_export_reproduces_its_heldout_rows(tmp_path):
    """apf_s8's selected, earliest and last picks are one step (one export, cheap): three of its
    45 held-out episodes, run out of order (a failure among them: its NaN columns) from the
    committed export_selected/ and export_last/ alone, give the committed heldout.csv rows, every
    column -- and so the checkpoint path's numbers, and rows that do not depend on the episodes
    run before them."""
    run = CONFIRMATORY / "apf_s8"
    episodes = [24, 23, 20]
    out = H.heldout_run(run, from_exports=True, out_dir=tmp_path, episodes=episodes, log=lambda *_: None)
    assert out["files"] == {"selected": "export_selected", "earliest": "export_selected", "last": "export_last"}
    assert out["protocol"]["weights"] == "exports" and out["protocol"]["episodes"] == episodes
    committed = {(r["pick"], r["episode_seed"]): r for r in H.read_rows(run / "heldout.csv")}
    got = H.read_rows(tmp_path / "heldout.csv")
    assert [(r["pick"], int(r["episode_seed"])) for r in got] == [(p, H.HELDOUT_SEED + k) for p in H.PICKS for k in episodes]
    old = list(next(iter(committed.values())))
    assert [c for c in got[0] if c in old] == old                    # the committed columns, in order
    assert set(got[0]) - set(old) <= set(READING_COLUMNS)            # columns newer than the record
    assert any(r["success"] == "0" for r in got) and any(r["success"] == "1" for r in got)
    for r in got:
        want = committed[(r["pick"], r["episode_seed"])]
        bad = {c: (r[c], want[c]) for c in want if not same_value(r[c], want[c])}
        assert not bad, f"{r['pick']} episode {r['episode_seed']}: {bad}"
    assert not any(tmp_path.glob("export_*"))   # an evaluation only: nothing exported


def test_an_export_of_another_step_is_refused(tmp_path):
    """export_sources checks each export's source.physics_step against its pick in eval.csv."""
    import shutil

    run = tmp_path / "apf_s8"
    shutil.copytree(CONFIRMATORY / "apf_s8", run, ignore=shutil.ignore_patterns("trajectories"))
    steps = H.picks(H.evaluations(H.read_rows(run / "eval.csv")))
    with pytest.raises(H.HeldoutError, match=r"source.physics_step=5000116, the last pick .* is step 1"):
        H.export_sources(run, {**steps, "last": 1})
    shutil.rmtree(run / "export_last")
    with pytest.raises(H.HeldoutError, match="export_last: no policy.json"):
        H.export_sources(run, steps)


def test_an_export_from_another_run_is_refused(tmp_path):
    """open_policy refuses an export whose run config is not the run dir's config.yaml."""
    from parl.replay.policies import PolicySourceError, open_policy

    with pytest.raises(PolicySourceError, match=r"run_config\.\S+ differs from .*apf_s8/config.yaml"):
        open_policy(CONFIRMATORY / "vices_s0" / "export_selected", CONFIRMATORY / "apf_s8", seed=0)


def test_from_exports_needs_out(capsys):
    with pytest.raises(SystemExit):
        H.main([str(CONFIRMATORY / "apf_s8"), "--from-exports"])
    assert "--from-exports needs --out" in capsys.readouterr().err


def test_the_offgrid_set_draws_its_hole_offsets_from_the_training_range(tmp_path):
    """--offgrid: episode k's hole offset is the task's own first draw from seed OFFGRID_SEED + k,
    U(+-hole_offset_range) on x and y (peg-in-hole's training distribution, off the grid's cells),
    in heldout_offgrid.csv with heldout.csv's columns; the grid set's files are left alone."""
    from omegaconf import OmegaConf

    run = CONFIRMATORY / "apf_s8"
    out = H.heldout_run(run, from_exports=True, out_dir=tmp_path, episodes=[1, 0], offgrid=True, log=lambda *_: None)
    assert out["protocol"]["seed_first"] == H.OFFGRID_SEED and out["protocol"]["episodes_n"] == 45
    assert not (tmp_path / "heldout.csv").exists() and (tmp_path / "heldout_offgrid.json").is_file()
    rows = H.read_rows(tmp_path / "heldout_offgrid.csv")
    assert set(H.read_rows(run / "heldout.csv")[0]) <= set(rows[0])   # the grid set's columns (and newer ones)
    r = float(OmegaConf.load(run / "config.yaml").env.task.hole_offset_range)
    grid = set(OmegaConf.load(run / "config.yaml").eval.grid_mm)
    for row in rows[:2]:   # the selected pick; earliest and last are the same step
        seed = int(row["episode_seed"])
        want = 1000.0 * np.random.default_rng(seed).uniform(-r, r, size=2)
        got = np.array([float(row["grid_x_mm"]), float(row["grid_y_mm"])])
        assert np.allclose(got, want, rtol=0, atol=1e-9) and not set(got) & grid
    assert [int(x["episode_seed"]) for x in rows[:2]] == [H.OFFGRID_SEED + 1, H.OFFGRID_SEED]


def test_offgrid_seeds_that_meet_the_grid_set_are_refused(tmp_path):
    with pytest.raises(H.HeldoutError, match=r"overlap the held-out grid seeds \[7000000, 7000045\)"):
        H.heldout_run(CONFIRMATORY / "apf_s8", seed=H.HELDOUT_SEED + 40, from_exports=True, out_dir=tmp_path,
                      offgrid=True, log=lambda *_: None)


def test_a_committed_record_is_refreshed_in_place_only_where_it_reproduces(tmp_path):
    """--refresh-record: the exported picks evaluated again, every committed cell checked, the
    columns the record lacks (the peak force and A_RMS readings) added; a committed cell that
    does not reproduce stops it with nothing written."""
    import shutil
    new_cols = READING_COLUMNS

    def as_before_the_columns(run):   # the record as phase columns v3 wrote it
        rows = [{k: v for k, v in r.items() if k not in new_cols} for r in H.read_rows(run / "heldout.csv")]
        H.write_csv(run / "heldout.csv", rows)
        h = json.loads((run / "heldout.json").read_text())
        h["protocol"]["phase_columns"] = 3
        h["protocol"].pop("refreshed_from_exports", None)
        (run / "heldout.json").write_text(json.dumps(h))

    run = tmp_path / "apf_s8"
    shutil.copytree(CONFIRMATORY / "apf_s8", run)
    as_before_the_columns(run)
    before = H.read_rows(run / "heldout.csv")
    assert "peak_force_10hz" not in before[0] and "A_RMS readings" in H.stale(run)
    added = H.refresh_record(run, log=lambda *_: None, episodes=[2])
    assert added == list(READING_COLUMNS)
    after = H.read_rows(run / "heldout.csv")
    assert [{k: r[k] for k in before[0]} for r in after] == before            # the committed cells as they were
    assert list(after[0]) == list(H.read_rows(CONFIRMATORY / "apf_s8" / "heldout.csv")[0])   # in a fresh evaluation's order
    got = {(r["pick"], int(r["episode_seed"])): r for r in after}
    assert float(got[("selected", H.HELDOUT_SEED + 2)]["peak_force_10hz"]) > 0
    assert got[("selected", H.HELDOUT_SEED + 3)]["peak_force_10hz"] == "nan"  # not evaluated
    assert H.stale(run) == "" and json.loads((run / "heldout.json").read_text())["protocol"]["refreshed_from_exports"]["picks"] == sorted(H.PICKS)
    # a tampered record: refused, nothing written
    shutil.copytree(CONFIRMATORY / "apf_s8", tmp_path / "bad")
    as_before_the_columns(tmp_path / "bad")
    rows = H.read_rows(tmp_path / "bad" / "heldout.csv")
    k = next(i for i, r in enumerate(rows) if r["pick"] == "selected" and int(r["episode_seed"]) == H.HELDOUT_SEED + 2)
    rows[k]["peak_force"] = str(float(rows[k]["peak_force"]) + 1.0)
    H.write_csv(tmp_path / "bad" / "heldout.csv", rows)
    text = (tmp_path / "bad" / "heldout.csv").read_text()
    with pytest.raises(H.HeldoutError, match="does not reproduce its committed peak_force"):
        H.refresh_record(tmp_path / "bad", log=lambda *_: None, episodes=[2])
    assert (tmp_path / "bad" / "heldout.csv").read_text() == text


def test_an_export_written_before_its_runs_resume_bookkeeping_opens_against_it():
    """apf_s3's export lacks resume_allow, its config.yaml has resume_allow: [] (how the run was
    continued, not what it trained): the two are one run."""
    from parl.replay.policies import open_policy
    rp = open_policy(CONFIRMATORY / "apf_s3" / "export_selected", CONFIRMATORY / "apf_s3", seed=0)
    rp.close()
