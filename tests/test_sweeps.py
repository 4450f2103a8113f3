"""Sweeps that never overwrite each other and survive interruption (issue #15): one run dir per
job for any sweep, a run dir of another config refused, rerunning a sweep continues unfinished
jobs and skips finished ones (also after SIGKILL of the whole sweep), SIGUSR2 checkpoints and
exits cleanly (and hands the signal to the handler that was there, as submitit's), wall-clock
checkpoints leave the trajectory untouched, and best.pt is the best evaluation by the one rule."""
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
from conftest import wait_for_train_rows
import torch

ROOT = Path(__file__).resolve().parents[1]
PY = [sys.executable, "-m", "parl.main"]


def rows(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def no_wall(rs):
    return [{k: v for k, v in r.items() if k != "wall_time"} for r in rs]


def sh(args, timeout=300, check=True):
    p = subprocess.run([*PY, *args], cwd=ROOT, capture_output=True, text=True, timeout=timeout)
    if check and p.returncode != 0:
        raise AssertionError(f"parl.main {' '.join(args)} failed ({p.returncode}):\n{p.stderr[-3000:]}")
    return p


def job_dirs(sweep: Path) -> list[Path]:
    return sorted(p for p in sweep.iterdir() if p.is_dir() and not p.name.startswith("."))


@pytest.mark.long
def test_lr_sweep_gets_one_run_dir_per_job_and_a_rerun_skips_finished_jobs(tmp_path):
    sweep = tmp_path / "lr"
    args = ["-m", "action=apf", "experiment=smoke", "algo.lr=1e-4,3e-4", f"hydra.sweep.dir={sweep}"]
    sh(args)
    jobs = job_dirs(sweep)
    assert [j.name for j in jobs] == ["action=apf,algo.lr=0.0001,experiment=smoke",
                                      "action=apf,algo.lr=0.0003,experiment=smoke"]
    import yaml
    lrs = [yaml.safe_load((j / "config.yaml").read_text())["algo"]["lr"] for j in jobs]
    assert lrs == [1e-4, 3e-4]
    before = {}
    for j in jobs:
        s = json.loads((j / "summary.json").read_text())
        assert s["finished"] and s["run_dir"] == str(j)
        before[j] = (rows(j / "train.csv"), rows(j / "eval.csv"))
        assert len(before[j][0]) == s["episodes"] >= 1 and len(before[j][1]) >= 1
    # The same command again: both jobs are finished, so both are skipped and nothing changes.
    p = sh(args)
    assert p.stderr.count("finished already") == 2, p.stderr[-2000:]
    for j in jobs:
        assert (rows(j / "train.csv"), rows(j / "eval.csv")) == before[j]


@pytest.mark.long
def test_run_dir_of_another_config_is_refused_naming_the_fields(tmp_path):
    run = tmp_path / "run"
    sh(["action=tcp_vel", "experiment=smoke", "budget.amount=1000", f"hydra.run.dir={run}"])
    cfg_before, train_before = (run / "config.yaml").read_text(), rows(run / "train.csv")
    p = sh(["action=tcp_vel", "experiment=smoke", "budget.amount=1000", "algo.lr=1e-4", "seed=4",
            f"hydra.run.dir={run}"], check=False)
    assert p.returncode == 2, p.stderr[-2000:]
    assert "holds a checkpoint of a different config" in p.stderr and "Traceback" not in p.stderr
    assert "algo.lr: 0.0003 in the run dir, 0.0001 now" in p.stderr and "seed: 0 in the run dir, 4 now" in p.stderr
    assert "run_name" in p.stderr and "budget" not in p.stderr.split("differing fields:")[1].split(". Use")[0]
    assert (run / "config.yaml").read_text() == cfg_before and rows(run / "train.csv") == train_before
    # Fields that do not change the run (progress, logger) do not count; explicit resume still works.
    p = sh(["action=tcp_vel", "experiment=smoke", "budget.amount=1000", "progress=true", "logger=csv",
            f"hydra.run.dir={run}"])
    assert "finished already" in p.stderr
    sh([f"resume={run}", f"hydra.run.dir={tmp_path / 'log'}"])
    assert rows(run / "train.csv") == train_before


def _sweep_cmd(sweep: Path) -> list[str]:
    return [*PY, "-m", "hydra/launcher=local2", "action=tcp_vel", "experiment=smoke", "seed=0,1",
            "budget.amount=6000", "eval.every=1500", "eval.at_start=true", f"hydra.sweep.dir={sweep}"]


@pytest.mark.long
def test_joblib_sweep_killed_with_sigkill_and_rerun_ends_with_the_uninterrupted_rows(tmp_path):
    ref, sweep = tmp_path / "ref", tmp_path / "killed"
    subprocess.run(_sweep_cmd(ref), cwd=ROOT, capture_output=True, timeout=300, check=True)
    # the uninterrupted sweep is joblib's 2-job multirun (hydra/launcher=local2) end to end
    import yaml
    launcher = yaml.safe_load((ref / "multirun.yaml").read_text())["hydra"]["launcher"]
    assert launcher["_target_"].endswith("hydra_joblib_launcher.joblib_launcher.JoblibLauncher")
    for seed, j in enumerate(job_dirs(ref)):
        summary = json.loads((j / "summary.json").read_text())
        assert summary["seed"] == seed and summary["finished"] and not summary["interrupted"]
        assert (j / "best.pt").is_file() and (j / "checkpoint.pt").is_file()
        assert len(rows(j / "train.csv")) == summary["episodes"] and len(rows(j / "eval.csv")) >= 1
    a, b = (rows(j / "eval.csv") for j in job_dirs(ref))
    assert [r["final_distance"] for r in a] != [r["final_distance"] for r in b]   # different seeds, different runs
    # The killed sweep: its own session, so SIGKILL reaches the launcher and both loky workers.
    proc = subprocess.Popen(_sweep_cmd(sweep), cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    t0 = time.time()

    def mid_run():
        for j in (job_dirs(sweep) if sweep.is_dir() else []):
            ev = j / "eval.csv"
            if ev.is_file() and len(rows(ev)) >= 2 and not (j / "summary.json").exists():
                return True
        return False

    while not mid_run():
        assert proc.poll() is None, "the sweep ended before it could be killed"
        assert time.time() - t0 < 240
        time.sleep(0.01)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    time.sleep(0.5)
    jobs = job_dirs(sweep)
    unfinished = [j for j in jobs if not (j / "summary.json").exists()]
    assert unfinished, "nothing was cut"
    p = subprocess.run(_sweep_cmd(sweep), cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]
    assert "continuing the same config" in p.stderr
    names = [j.name for j in job_dirs(sweep)]
    assert names == [j.name for j in job_dirs(ref)] and len(names) == 2
    for seed, n in enumerate(names):   # e.g. action=tcp_vel,budget.amount=6000,...,seed=0
        assert n.startswith("action=tcp_vel,budget.amount=6000,") and n.endswith(f",seed={seed}")
    for j, r in zip(job_dirs(sweep), job_dirs(ref)):
        assert rows(j / "eval.csv") == rows(r / "eval.csv"), j.name
        assert no_wall(rows(j / "train.csv")) == no_wall(rows(r / "train.csv")), j.name
        assert json.loads((j / "summary.json").read_text())["finished"]


# Runs parl.main under a SIGUSR2 handler installed before it, as submitit installs its requeue
# handler: the handler must be called after parl's checkpoint (it writes what it found).
WRAPPER = r"""
import runpy, signal, sys
from pathlib import Path
marker, run = Path(sys.argv[1]), Path(sys.argv[2])
def requeue(signum, frame):
    marker.write_text(f"{signal.Signals(signum).name} checkpoint={(run / 'checkpoint.pt').is_file()}")
signal.signal(signal.SIGUSR2, requeue)
sys.argv = ["parl.main", *sys.argv[3:]]
runpy.run_module("parl.main", run_name="__main__")
"""


@pytest.mark.long
def test_sigusr2_checkpoints_exits_cleanly_and_a_rerun_continues(tmp_path):
    run, marker = tmp_path / "usr2", tmp_path / "requeued"
    args = ["action=tcp_vel", "experiment=smoke", "budget.amount=8000", f"hydra.run.dir={run}"]
    proc = subprocess.Popen([sys.executable, "-c", WRAPPER, str(marker), str(run), *args], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_for_train_rows(proc, run)
    proc.send_signal(signal.SIGUSR2)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err[-2000:]
    assert "interrupted (SIGUSR2); checkpoint saved" in err and f"resume={run}" in err
    s = json.loads((run / "summary.json").read_text())
    assert s["interrupted"] and not s["finished"] and s["signal"] == "SIGUSR2" and s["physics_steps"] < 8000
    ck = torch.load(run / "checkpoint.pt", weights_only=True)
    assert ck["kind"] in ("signal", "eval") and ck["counters"]["physics"] == s["physics_steps"]
    assert marker.read_text() == "SIGUSR2 checkpoint=True"   # the previous handler ran, after the checkpoint
    n = len(rows(run / "train.csv"))
    p = sh(args)   # the same command: continues the unfinished run dir
    assert "continuing the same config" in p.stderr
    train = rows(run / "train.csv")
    assert len(train) > n and int(train[-1]["physics_step"]) >= 8000 - 16
    assert [int(r["episode"]) for r in train] == list(range(1, len(train) + 1))   # no gap, no duplicate
    assert json.loads((run / "summary.json").read_text())["finished"]


@pytest.fixture
def compose_cfg():
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        yield lambda *ov: compose(config_name="config", overrides=list(ov))
    GlobalHydra.instance().clear()


def test_wall_clock_checkpoints_do_not_change_the_run(compose_cfg, tmp_path, monkeypatch):
    import parl.training.loop as loop
    kinds = []
    real = loop.save_atomic

    def spy(obj, path, **kw):
        if Path(path).name == "checkpoint.pt":
            kinds.append(obj["kind"])
        real(obj, path, **kw)

    monkeypatch.setattr(loop, "save_atomic", spy)
    ov = ["action=tcp_pose", "experiment=smoke", "seed=3", "eval.every=2000"]
    loop.train(compose_cfg(*ov, "checkpoint_every_s=0"), tmp_path / "a")
    assert set(kinds) == {"eval"}
    kinds.clear()
    loop.train(compose_cfg(*ov, "checkpoint_every_s=1e-9"), tmp_path / "b")   # after every batch
    assert kinds.count("interval") >= 10 and kinds[-1] == "eval"
    assert rows(tmp_path / "a" / "eval.csv") == rows(tmp_path / "b" / "eval.csv")
    assert no_wall(rows(tmp_path / "a" / "train.csv")) == no_wall(rows(tmp_path / "b" / "train.csv"))


def test_best_pt_is_the_checkpoint_with_the_best_evaluation(compose_cfg, tmp_path):
    from parl.evaluation.registry import aggregate
    from parl.evaluation.selection import select_best_checkpoint
    from parl.report.summary import best_checkpoint
    from parl.report.load import load_run
    from parl.training.loop import train
    run = tmp_path / "best"
    cfg = compose_cfg("action=tcp_vel", "experiment=smoke", "seed=1", "budget.amount=6000", "eval.every=750",
                      "eval.grid_mm=[-20.0,20.0]", "eval.at_start=true")
    from omegaconf import OmegaConf
    run.mkdir()
    (run / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))   # as parl.main writes it
    s = train(cfg, run)
    ev = rows(run / "eval.csv")
    steps = sorted({int(r["physics_step"]) for r in ev})
    assert len(steps) >= 8
    by = {st: [r for r in ev if int(r["physics_step"]) == st] for st in steps}
    aggs = {st: aggregate([{"success": int(r["success"]), "final_distance": float(r["final_distance"])}
                           for r in rs]) for st, rs in by.items()}
    best = torch.load(run / "best.pt", weights_only=True)
    # The loop, the metrics and the report agree, and it is the maximum by hand.
    want = max(steps, key=lambda st: (aggs[st]["success_rate"], -aggs[st]["final_distance"], -st))
    picked = select_best_checkpoint([{"step": int(r["physics_step"]), "success": int(r["success"]),
                                      "final_distance": float(r["final_distance"])} for r in ev])
    assert best["physics_step"] == want == picked == s["best"]["physics_step"]
    assert best_checkpoint(load_run(run))["step"] == want
    assert best["eval"]["success_rate"] == aggs[want]["success_rate"]
    assert best["eval"]["final_distance"] == pytest.approx(aggs[want]["final_distance"], rel=1e-12)
    assert len({aggs[st]["final_distance"] for st in steps}) > 1     # a real choice was made


def test_job_dir_names_do_not_depend_on_the_launchers_boolean_spelling():
    """joblib writes `eval.at_start=True`, the basic launcher `eval.at_start=true`: one dir for both."""
    from parl.main import job_dir_name

    assert job_dir_name("eval.at_start=True,seed=0") == job_dir_name("eval.at_start=true,seed=0") \
        == "eval.at_start=true,seed=0"
    assert job_dir_name("progress=False") == "progress=false"
    assert job_dir_name("run_name=Trueish,x=a/b") == "run_name=Trueish,x=a_b"   # only whole values
    assert job_dir_name("") == "default"


def test_row_writer_continues_an_older_file_in_its_own_columns(tmp_path):
    # a run dir written before a column existed is resumed by newer code: rows must keep the
    # file's header (an extra field per row would make the CSV unreadable)
    from parl.training.csv_rows import RowWriter
    p = tmp_path / "eval.csv"
    w = RowWriter(p, ["a", "b"])
    w.write([{"a": 1, "b": 2}])
    w.close()
    w = RowWriter(p, ["a", "b", "sim_error"])
    w.write([{"a": 3, "b": 4, "sim_error": 1}])
    w.close()
    assert p.read_text().splitlines() == ["a,b", "1,2", "3,4"] and w.rows == 2
    w = RowWriter(tmp_path / "new.csv", ["a", "b", "sim_error"])
    w.write([{"a": 3, "b": 4, "sim_error": 1}])
    w.close()
    assert (tmp_path / "new.csv").read_text().splitlines() == ["a,b,sim_error", "3,4,1"]


def test_a_failing_job_of_a_multirun_says_so_when_it_fails(tmp_path):
    """Hydra keeps a failed job's exception until the whole batch has run; parl prints it at once
    (the confirmatory queue lost two runs silently that way). The learner factory, an allowed
    module of the user's, takes (algo, env, device) and so passes validation, then fails when the
    loop calls it."""
    import os
    mods = tmp_path / "mods"
    mods.mkdir()
    (mods / "broken_learner.py").write_text("def make(algo, env, device):\n    raise TypeError('broken_learner.make: no learner')\n")
    env = {**os.environ, "PYTHONPATH": f"{mods}{os.pathsep}{ROOT}", "PARL_ALLOW_CODE": "broken_learner"}
    p = subprocess.run([*PY, "-m", "experiment=smoke", "seed=0", "algo.name=broken", "+algo.cls=broken_learner.make",
                        f"hydra.sweep.dir={tmp_path / 'sw'}"], cwd=ROOT, capture_output=True, text=True, timeout=300, env=env)
    assert p.returncode != 0
    said = p.stderr.split("the job failed", 1)
    assert len(said) == 2 and "seed=0" in said[0].splitlines()[-1], p.stderr[-3000:]
    assert "TypeError" in said[1] and "broken_learner.make: no learner" in said[1]
