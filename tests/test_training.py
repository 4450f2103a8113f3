"""Training pipeline: config composition, validation errors, smoke runs, exact resume after
SIGKILL, determinism. Runs go through `python -m parl.main` in subprocesses, as a user runs them."""
from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
from conftest import wait_for_train_rows
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from omegaconf import OmegaConf

from parl.config import env_kwargs, validate
from parl.interfaces import INTERFACES
from parl.paths import CONF_DIR
from parl.csv_schema import EVAL_COLUMNS, TRAIN_COLUMNS

ACTIONS = sorted(INTERFACES)   # every registered interface
ROOT = Path(__file__).resolve().parents[1]


def run_main(*overrides, timeout=300, check=True):
    proc = subprocess.run([sys.executable, "-m", "parl.main", *overrides], cwd=ROOT, capture_output=True,
                          text=True, timeout=timeout)
    if check and proc.returncode != 0:
        raise AssertionError(f"parl.main failed ({proc.returncode}):\n{proc.stderr[-3000:]}")
    return proc


def read_csv(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def without_wall_time(rows):
    return [{k: v for k, v in r.items() if k != "wall_time"} for r in rows]


@pytest.fixture
def hydra_conf():
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        yield
    GlobalHydra.instance().clear()


PAPER_SAC = {"apf": (5e-4, 0.6, 60000, 888), "tcp_vel": (3e-4, 0.995, 200000, 30000),
             "tcp_pose": (3e-4, 0.995, 200000, 30000), "vices": (3e-4, 0.995, 200000, 30000)}


# None: no preset given, i.e. the default experiment=quick; "~experiment": none at all (conf/config.yaml's budget)
BUDGETS = {None: ("decisions", 3_000, 500), "~experiment": ("decisions", 5_000_000, 250_000),
           "paper": ("decisions", 5_000_000, 250_000),
           "equal_time": ("physics_steps", 5_000_000, 250_000), "equal_decisions": ("decisions", 10_000, 2_500),
           "quick": ("decisions", 3_000, 500), "smoke": ("physics_steps", 4000, 2000)}


# the conf/tuned/<action>/<set>.yaml each preset reads (equal time reuses the equal-decisions search, issue #19;
# a baseline's quick run is the start of an equal-time run: conf/tuned/<action>/quick.yaml names the same values)
TUNED_SET = {"equal_decisions": "equal_decisions", "equal_time": "equal_decisions",
             "quick": "equal_decisions", None: "equal_decisions"}
# a baseline's quick budget (conf/tuned/<action>/quick.yaml): the first 1.5x10^6 physics steps of equal_time
QUICK_BASELINE = ("physics_steps", 1_500_000, 250_000)


@pytest.mark.parametrize("action", ACTIONS)
@pytest.mark.parametrize("experiment", [None, "~experiment", "smoke", "quick", "paper", "equal_time", "equal_decisions"])
@pytest.mark.parametrize("logger", ["wandb", "csv", "none"])   # tensorboard: tests/test_logger_precedence.py
def test_every_config_combination_composes_and_validates(hydra_conf, action, experiment, logger):
    overrides = [f"action={action}", f"logger={logger}"]
    overrides += [] if experiment is None else ["~experiment"] if experiment == "~experiment" else [f"experiment={experiment}"]
    cfg = compose(config_name="config", overrides=overrides)
    quick = experiment in (None, "quick")   # no preset given runs experiment=quick
    want = QUICK_BASELINE if quick and action != "apf" else BUDGETS[experiment]
    assert (cfg.budget.unit, cfg.budget.amount, cfg.eval.every) == want
    if quick:
        assert cfg.eval.at_start
        if action != "apf":   # the start of an equal-time run: the same config up to the budget
            et = compose(config_name="config", overrides=[f"action={action}", f"logger={logger}",
                                                          "experiment=equal_time", "budget.amount=1500000"])
            assert OmegaConf.to_container(cfg, resolve=True) == OmegaConf.to_container(et, resolve=True)
    validate(cfg)
    assert env_kwargs(cfg)["action"] == action
    a = cfg.algo
    lr, gamma, buf, warm = PAPER_SAC[action]
    tuned = Path(CONF_DIR) / "tuned" / action / f"{TUNED_SET.get(experiment)}.yaml"
    if tuned.is_file() and not (quick and action == "apf"):   # PA-RL's quick keeps the paper's values   # per-method values of a preset's recorded search override the paper's
        t = OmegaConf.load(tuned).algo
        lr = t.get("lr", lr)
        assert a.alpha_init == t.get("alpha_init", 1.0)
    assert (a.lr, a.gamma) == (lr, gamma)
    if experiment == "equal_decisions":   # one warm-up rule for every method
        assert a.warmup_fraction == 0.1
    if experiment in (None, "~experiment", "paper", "equal_time", "equal_decisions", "quick"):
        assert (a.buffer_size, a.warmup_decisions, a.get("warmup_scale", 1.0)) == (buf, warm, 1.0)
        assert (a.batch_size, a.tau, list(a.hidden_sizes)) == (256, 0.005, [256, 256])
    assert cfg.logger.backend == logger   # an explicit logger=<name> wins over every preset (smoke's none too)


BAD_CONFIGS = [
    ("action.name=bogus", "action.name"),
    ("env.controller.stiffness=[1000,-5,1000]", "stiffness"),
    ("env.controller.damping_ratio=0", "damping_ratio"),
    ("action.gaussian_sigma_ranges_mm=[[20,80],[-8,30]]", "gaussian_sigma_ranges_mm"),
    ("action.linear_weight_range=[0.8,0.2]", "linear_weight_range"),
    ("eval.grid_mm=[]", "eval.grid_mm"),
    ("algo.warmup_decisions=100000", "algo.warmup_decisions"),
    ("budget.unit=seconds", "budget.unit"),
    ("budget.amount=0", "budget.amount"),
    ("eval.every=0", "eval.every"),
    ("checkpoint_every_s=-1", "checkpoint_every_s"),
    ("algo.gamma=1.5", "algo.gamma"),
    ("env.bounds.l_max=-0.01", "l_max"),
    ("env.task.timeout=0.01", "timeout"),
    ("+env.controller.stiffnes=[1,2,3]", "env.controller.stiffnes"),   # unknown key (OmegaConf structured)
    ("env.controller.damping_ratio=abc", "env.controller.damping_ratio"),   # wrong type
    ("env.task.frozen_noise=maybe", "env.task.frozen_noise"),
    ("algo.success_value=maybe", "algo.success_value"),
]


@pytest.mark.parametrize("override,field", BAD_CONFIGS)
def test_bad_config_is_rejected_naming_the_field(hydra_conf, override, field):
    from parl.config import ConfigError
    cfg = compose(config_name="config", overrides=["experiment=smoke", override])
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        validate(cfg)


def test_env_key_and_type_errors_name_the_path_and_what_is_allowed(hydra_conf):
    """env.* groups are checked by OmegaConf structured configs of their dataclasses; the error is
    still one ConfigError line naming the full path and the allowed fields / expected type."""
    from parl.config import ConfigError
    cases = [("+env.controller.stiffnes=[1,2,3]",
              r"^env\.controller\.stiffnes: unknown field of env\.controller; allowed fields: stiffness, damping_ratio, "
              r"effective_mass,"),
             ("+env.obs_scale.len=1", r"^env\.obs_scale\.len: unknown field of env\.obs_scale; allowed fields: length, force, torque, "
                                                "velocity$"),
             ("env.controller.damping_ratio=abc", r"^env\.controller\.damping_ratio='abc': expected float \("),
             ("env.controller.stiffness=5", r"^env\.controller\.stiffness=5: expected tuple\[float, float, float\]"),
             ("env.task.goal_obs_noise_std=[0.1,a,0.1]", r"^env\.task\.goal_obs_noise_std\[1\]='a': expected tuple\[float, float, float\] \(Value 'a'")]
    for override, match in cases:
        cfg = compose(config_name="config", overrides=["experiment=smoke", override])
        with pytest.raises(ConfigError, match=match) as e:
            validate(cfg)
        assert "\n" not in str(e.value)
    # the objects are the dataclasses' own: tuple fields are tuples, numbers floats
    kw = env_kwargs(compose(config_name="config", overrides=["experiment=smoke", "env.controller.stiffness=[800,900,1000]"]))
    assert kw["gains"].stiffness == (800.0, 900.0, 1000.0) and isinstance(kw["gains"].stiffness, tuple)
    assert isinstance(kw["task"].goal_obs_noise_std, tuple) and isinstance(kw["task"].timeout, float)


# One case by subprocess (python -m parl.main as a user runs it); tests/test_train_refusals.py
# runs the others through the same entry function in process.
@pytest.mark.parametrize("override,field", [BAD_CONFIGS[1]])
def test_bad_config_exits_2_before_writing_anything(tmp_path, override, field):
    proc = run_main("experiment=smoke", override, f"hydra.run.dir={tmp_path / 'run'}", check=False, timeout=120)
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert field in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "run" / "train.csv").exists() and not (tmp_path / "run" / "config.yaml").exists()


@pytest.mark.parametrize("action", ACTIONS)
def test_smoke_run_writes_sane_outputs(tmp_path, action):
    run = tmp_path / action
    proc = run_main(f"action={action}", "experiment=smoke", "seed=3", f"hydra.run.dir={run}")
    assert "outputs in" in proc.stdout
    for name in ("config.yaml", "train.csv", "eval.csv", "checkpoint.pt", "best.pt", "summary.json"):
        assert (run / name).is_file(), name
    assert list((run / "trajectories").glob("eval_*.npz"))
    train, ev = read_csv(run / "train.csv"), read_csv(run / "eval.csv")
    assert list(train[0]) == TRAIN_COLUMNS and list(ev[0]) == EVAL_COLUMNS
    assert len(ev) == 2     # two checkpoints x one grid position x one trial
    for r in train:
        assert r["success"] in ("0", "1") and float(r["final_distance"]) >= 0
        assert int(r["physics_step"]) > 0 and int(r["decision_step"]) > 0
    for r in ev:
        assert r["success"] in ("0", "1")
        for k in ("final_distance", "peak_force", "torque_variation", "rms_acceleration", "path_length"):
            v = float(r[k])
            assert v >= 0 and v == v and v < 1e4, (k, v)


def test_same_seed_gives_identical_csvs(hydra_conf, tmp_path):
    # In-process (the CLI path is covered above): three trainings without three interpreter start-ups.
    from parl.training.loop import train

    def run(name, seed):
        cfg = compose(config_name="config", overrides=["action=tcp_pose", "experiment=smoke", f"seed={seed}"])
        train(cfg, tmp_path / name)
        return read_csv(tmp_path / name / "eval.csv"), without_wall_time(read_csv(tmp_path / name / "train.csv"))

    a, b, c = run("a", 5), run("b", 5), run("c", 6)
    assert a == b
    assert a[1] != c[1]


def _kill_when(proc, run: Path, predicate, timeout=120):
    t0 = time.time()
    while time.time() - t0 < timeout:
        if proc.poll() is not None:
            return False
        if predicate(run):
            os.kill(proc.pid, signal.SIGKILL)
            proc.wait()
            return True
        time.sleep(0.01)
    raise AssertionError("kill condition never met")


@pytest.mark.long
def test_sigkill_and_resume_loses_and_duplicates_no_rows(tmp_path):
    # 0.5 s episodes (31 decisions) end between the evaluations (every 94 decisions), so train.csv
    # has rows to compare
    common = ["action=tcp_vel", "experiment=smoke", "seed=2", "budget.amount=6000", "eval.every=1500",
              "env.task.timeout=0.5", "env.task.success_hold=0.1"]
    ref = tmp_path / "ref"
    run_main(*common, f"hydra.run.dir={ref}")
    run = tmp_path / "killed"
    kills = 0
    # Kill at several points: right after the first checkpoint lands, while the second
    # checkpoint is being written (its temporary file exists), and mid-training between them.
    predicates = [lambda r: (r / "checkpoint.pt").exists(),
                  lambda r: (r / "checkpoint.pt.tmp").exists(),
                  lambda r: len(read_csv(r / "eval.csv")) >= 3 if (r / "eval.csv").exists() else False]
    resume = []
    for pred in predicates:
        proc = subprocess.Popen([sys.executable, "-m", "parl.main", *common, *resume, f"hydra.run.dir={run}"],
                                cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        if _kill_when(proc, run, pred):
            kills += 1
        resume = [f"resume={run}"]
        if not (run / "checkpoint.pt").exists():
            resume = []      # killed before any checkpoint: start over
    run_main(*common, *resume, f"hydra.run.dir={run}" if not resume else f"hydra.run.dir={tmp_path / 'log'}")
    assert kills >= 2
    # where the wall clock went, over every session (summary.json "time_s", parl.training.timing)
    t = json.loads((run / "summary.json").read_text())["time_s"]
    assert {"collect", "update", "eval", "checkpoint"} <= set(t["blocks"])
    assert sum(t["blocks"].values()) + t["other"] == pytest.approx(json.loads((run / "summary.json").read_text())["wall_time_s"], abs=0.05)
    assert sum(t["share"].values()) == pytest.approx(1.0, abs=1e-3)
    ck = torch.load(run / "checkpoint.pt", weights_only=True)
    assert ck["counters"]["block_seconds"]["update"] > 0      # kept across the kills
    assert read_csv(run / "eval.csv") == read_csv(ref / "eval.csv")
    assert without_wall_time(read_csv(run / "train.csv")) == without_wall_time(read_csv(ref / "train.csv"))
    # the learner columns are among the identical ones: filled once updates began
    assert len(read_csv(ref / "train.csv")) >= 6 and any(r["q_policy"] != "" for r in read_csv(ref / "train.csv"))


def test_diverging_simulation_is_truncated_counted_and_training_continues(tmp_path):
    """A stiffness the config refuses (parl.config.parts.STIFFNESS_MAX: the 1 kHz sim diverges above it)
    let through in the child only, to make every episode diverge."""
    run = tmp_path / "diverge"
    code = ("import sys, parl.config.parts as c; c.STIFFNESS_MAX = 1e9; from parl.main import main; "
            f"sys.argv = ['parl-train', 'action=tcp_vel', 'experiment=smoke', 'env.controller.stiffness=[1e8,1e8,1e8]', "
            f"'hydra.run.dir={run}']; main()")
    p = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]
    train = read_csv(run / "train.csv")
    assert train and all(r["sim_error"] == "1" for r in train)
    assert int(train[-1]["physics_step"]) >= 4000 - 16       # the whole budget ran despite the faults
    import json
    assert json.loads((run / "summary.json").read_text())["sim_errors"] >= len(train)


@pytest.mark.long
def test_sigint_checkpoints_and_says_how_to_resume(tmp_path):
    run = tmp_path / "int"
    args = ["action=tcp_vel", "experiment=smoke", "budget.amount=8000", f"hydra.run.dir={run}"]
    proc = subprocess.Popen([sys.executable, "-m", "parl.main", *args], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    wait_for_train_rows(proc, run)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err[-2000:]
    assert f"resume={run}" in err
    import json
    summary = json.loads((run / "summary.json").read_text())
    assert summary["interrupted"] and summary["physics_steps"] < 8000
    rows_before = len(read_csv(run / "train.csv"))
    run_main(f"resume={run}", f"hydra.run.dir={tmp_path / 'log'}")
    train = read_csv(run / "train.csv")
    assert len(train) > rows_before and int(train[-1]["physics_step"]) >= 8000 - 16
    assert [int(r["episode"]) for r in train] == list(range(1, len(train) + 1))   # no gap, no duplicate


def test_training_collector_keeps_no_trajectory_ids_and_collects_the_same_data():
    """make_collector turns trajectory ids off (nothing reads them); with the same seeds its batches
    hold exactly what a Collector with ids collects, across an episode end, minus the id entry."""
    from torchrl.collectors import Collector
    from torchrl.envs.utils import RandomPolicy

    from parl.envs.factory import make_env
    from parl.tasks.peg_in_hole import TaskConfig
    from parl.training.loop import make_collector

    def batches(make):
        # 0.2 s episodes = 12-13 decisions: the 40 frames cross episode ends
        env = make_env(action="tcp_vel", seed=5, task=TaskConfig(timeout=0.2, success_hold=0.1))
        torch.manual_seed(0)
        col = make(env, RandomPolicy(env.action_spec))
        col.reset()
        it = iter(col)
        out = [next(it) for _ in range(5)]
        col.shutdown()
        return torch.cat(out)

    lean = batches(lambda env, pol: make_collector(env, pol, 8))
    full = batches(lambda env, pol: Collector(env, pol, frames_per_batch=8, total_frames=-1,
                                              auto_register_policy_transforms=False, device=torch.device("cpu")))
    assert "collector" not in lean.keys() and ("collector", "traj_ids") in full.keys(True)
    assert int(lean["next", "done"].sum()) >= 2
    keys = set(full.exclude("collector").keys(True, True))
    assert set(lean.keys(True, True)) == keys
    for k in keys:
        assert torch.equal(lean[k], full[k]), k
