"""Resume never rewrites history (issue #34, item 4): the checkpoint's stored config is the run's
config (a differing config.yaml or override is refused naming the fields; resume_allow applies
listed ones and records them), CSVs shorter than the checkpoint's counts are refused, a torn
checkpoint.pt stops the resume with its reason and, when asked (resume_checkpoint=previous),
continues from checkpoint.prev.pt to exactly the rows of an uninterrupted run, and garbled config.yaml / summary.json give a message, not a traceback."""
from __future__ import annotations

import csv
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from parl.training.checkpoint import CheckpointError, load_resume_checkpoint, save_atomic
from parl.training.loop import check_resume_rows
from parl.training.resume import ResumeRefused, merge_allowed, record_changes, resume_config

ROOT = Path(__file__).resolve().parents[1]
# 0.5 s episodes end between the evaluations (every 1500 physics steps): train.csv has rows, and
# the run writes 4 eval checkpoints, so checkpoint.prev.pt is an evaluation's checkpoint too.
COMMON = ["action=tcp_vel", "experiment=smoke", "seed=2", "budget.amount=6000", "eval.every=1500",
          "env.task.timeout=0.5", "env.task.success_hold=0.1"]


def rows(p: Path) -> list[dict]:
    with open(p, newline="") as f:
        return list(csv.DictReader(f))


def no_wall(rs):
    return [{k: v for k, v in r.items() if k != "wall_time"} for r in rs]


def cli(*args, run: Path | None = None):
    return subprocess.Popen([sys.executable, "-m", "parl.main", *args, *([f"hydra.run.dir={run}"] if run else [])],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def finish(p, timeout=300):
    out, err = p.communicate(timeout=timeout)
    return p.returncode, err


STORED = {"seed": 0, "algo": {"lr": 3e-4, "gamma": 0.995}, "eval": {"every": 10}, "resume": None, "progress": True}


def test_a_differing_field_is_refused_naming_it_unless_allowed():
    edited = {**STORED, "algo": {"lr": 1e-3, "gamma": 0.995}, "progress": False}   # progress: no identity
    with pytest.raises(ResumeRefused, match=r"algo\.lr: 0\.0003 in the run dir, 0\.001 now"):
        resume_config(STORED, edited, {}, allow=[])
    cfg, changes = resume_config(STORED, edited, {}, allow=["algo.lr"])
    assert cfg["algo"]["lr"] == 1e-3 and changes == {"algo.lr": (3e-4, 1e-3)}
    # the command line wins over config.yaml, and a group in resume_allow covers its fields
    cfg, changes = resume_config(STORED, edited, {"algo.gamma": 0.9}, allow=["algo"])
    assert cfg["algo"] == {"lr": 1e-3, "gamma": 0.9} and set(changes) == {"algo.lr", "algo.gamma"}
    with pytest.raises(ResumeRefused, match=r"eval\.every"):
        resume_config(STORED, None, {"eval.every": 20}, allow=["algo"])
    assert merge_allowed(STORED, STORED, [])[1] == {}
    with pytest.raises(ResumeRefused, match=r"algo\.foo: '<absent>' in the run dir, 1 now"):
        merge_allowed(STORED, {**STORED, "algo": {**STORED["algo"], "foo": 1}}, [])


def test_changes_are_recorded(tmp_path):
    record_changes(tmp_path, {"algo.lr": (3e-4, 1e-3)}, {"physics_step": 4096})
    (line,) = (tmp_path / "config_changes.jsonl").read_text().splitlines()
    assert json.loads(line)["field"] == "algo.lr" and json.loads(line)["new"] == 1e-3 and json.loads(line)["physics_step"] == 4096


def test_csvs_shorter_than_the_checkpoint_are_refused(tmp_path):
    (tmp_path / "train.csv").write_text("a,b\n1,2\n")
    (tmp_path / "eval.csv").write_text("a,b\n1,2\n3,4\n")
    check_resume_rows(tmp_path, {"train_rows": 1, "eval_rows": 2})
    with pytest.raises(CheckpointError, match=r"train\.csv: 1 rows, the checkpoint counts 3.*gap"):
        check_resume_rows(tmp_path, {"train_rows": 3, "eval_rows": 2})


def _ck(n):
    return {"replay_buffer": {}, "counters": {"physics": n}, "rng": {}, "config": {"seed": 0}}


def test_a_torn_checkpoint_stops_the_resume_unless_the_previous_one_is_asked_for(tmp_path):
    f = tmp_path / "checkpoint.pt"
    save_atomic(_ck(1), f, keep_previous=True)
    save_atomic(_ck(2), f, keep_previous=True)
    assert load_resume_checkpoint(tmp_path)[0]["counters"]["physics"] == 2
    f.write_bytes(f.read_bytes()[:200])
    # never passed over silently: the reason, and the way on
    with pytest.raises(CheckpointError, match=r"checkpoint\.pt: cannot read.*checkpoint\.prev\.pt reads \(1 physics "
                       r"steps\): rerun the same command with resume_checkpoint=previous"):
        load_resume_checkpoint(tmp_path)
    said = []
    ck, path = load_resume_checkpoint(tmp_path, "previous", warn=said.append)
    assert path.name == "checkpoint.prev.pt" and ck["counters"]["physics"] == 1
    assert "continuing from the previous checkpoint" in said[0]
    (tmp_path / "checkpoint.prev.pt").write_bytes(b"garbage")
    with pytest.raises(CheckpointError, match=r"checkpoint\.pt: cannot read.*the previous one does not read either"):
        load_resume_checkpoint(tmp_path)
    with pytest.raises(CheckpointError, match=r"checkpoint\.prev\.pt: cannot read"):
        load_resume_checkpoint(tmp_path, "previous")
    torch.save({"counters": {}}, f)      # reads, but is not a training checkpoint
    (tmp_path / "checkpoint.prev.pt").unlink()
    with pytest.raises(CheckpointError, match=r"not a training checkpoint.*no previous checkpoint"):
        load_resume_checkpoint(tmp_path)
    with pytest.raises(CheckpointError, match=r"resume_checkpoint=previous: .*checkpoint\.prev\.pt does not exist"):
        load_resume_checkpoint(tmp_path, "previous")


def test_a_foreign_pickle_in_checkpoint_pt_is_named_and_not_passed_over(tmp_path):
    """A protocol-4 pickle (not a torch file) where checkpoint.pt should be: the resume stops with
    the file's reason, although checkpoint.prev.pt reads."""
    import pickle
    save_atomic(_ck(1), tmp_path / "checkpoint.pt", keep_previous=True)
    save_atomic(_ck(2), tmp_path / "checkpoint.pt", keep_previous=True)
    (tmp_path / "checkpoint.pt").write_bytes(pickle.dumps(_ck(3), protocol=4))
    with pytest.raises(CheckpointError, match=r"checkpoint\.pt: .*resume_checkpoint=previous") as e:
        load_resume_checkpoint(tmp_path)
    assert "garbled" not in str(e.value), e.value
    assert load_resume_checkpoint(tmp_path, "previous")[0]["counters"]["physics"] == 1


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    ref = tmp_path_factory.mktemp("resume") / "ref"
    rc, err = finish(cli(*COMMON, run=ref))
    assert rc == 0, err[-3000:]
    assert (ref / "checkpoint.prev.pt").is_file()
    return ref


@pytest.mark.long
def test_resume_through_the_cli_never_rewrites_history(reference, tmp_path):
    torn, edited, short, garbled, lr = (tmp_path / n for n in ("torn", "edited", "short", "garbled", "lr"))
    for d in (torn, edited, short, garbled, lr):
        shutil.copytree(reference, d, ignore=shutil.ignore_patterns(".lock"))
    # torn checkpoint.pt of a run cut before its summary: refused, then continued from
    # checkpoint.prev.pt when asked (resume_checkpoint=previous)
    (torn / "checkpoint.pt").write_bytes((torn / "checkpoint.pt").read_bytes()[:1000])
    (torn / "summary.json").unlink()
    # an edited config.yaml (resume=): refused naming the field; then allowed and recorded
    (edited / "config.yaml").write_text((edited / "config.yaml").read_text().replace("gamma: 0.995", "gamma: 0.9"))
    # train.csv shorter than the checkpoint counts: refused
    n = len(rows(short / "train.csv"))
    lines = (short / "train.csv").read_text().splitlines(keepends=True)
    (short / "train.csv").write_text("".join(lines[:-2]))
    # garbled config.yaml and summary.json: a warning, the checkpoint's config, no traceback
    (garbled / "config.yaml").write_text("algo: [unclosed\n  : :")
    (garbled / "summary.json").write_text("{not json")
    rc, err = finish(cli(*COMMON, run=torn))
    assert rc == 2 and "cannot continue" in err and "resume_checkpoint=previous" in err and "Traceback" not in err, err
    assert len(err.strip().splitlines()) == 1, err
    procs = {"torn": cli(*COMMON, "resume_checkpoint=previous", run=torn),
             "edited": cli(f"resume={edited}", run=tmp_path / "log1"),
             "short": cli(*COMMON, run=short),
             "garbled": cli(f"resume={garbled}", run=tmp_path / "log2"),
             "lr": cli(f"resume={lr}", "algo.lr=1e-3", run=tmp_path / "log3")}
    res = {k: finish(p) for k, p in procs.items()}

    rc, err = res["torn"]
    assert rc == 0 and "continuing from the previous checkpoint" in err and "Traceback" not in err, err[-3000:]
    assert (torn / "checkpoint.skipped.pt").is_file()   # the torn file, set aside: not kept as the next previous
    assert rows(torn / "eval.csv") == rows(reference / "eval.csv")
    assert no_wall(rows(torn / "train.csv")) == no_wall(rows(reference / "train.csv"))

    rc, err = res["edited"]
    assert rc == 2 and "algo.gamma: 0.995 in the run dir, 0.9 now" in err and "resume_allow" in err, err[-3000:]
    assert "Traceback" not in err and not (edited / "config_changes.jsonl").exists()
    rc, err = finish(cli(f"resume={edited}", "resume_allow=[algo.gamma]", run=tmp_path / "log4"))
    assert rc == 0, err[-3000:]
    (change,) = [json.loads(x) for x in (edited / "config_changes.jsonl").read_text().splitlines()]
    assert (change["field"], change["old"], change["new"]) == ("algo.gamma", 0.995, 0.9)
    assert "algo.gamma: 0.995 -> 0.9" in err and "gamma: 0.9\n" in (edited / "config.yaml").read_text()

    rc, err = res["short"]
    assert rc == 2 and f"train.csv: {n - 2} rows, the checkpoint counts {n}" in err and "Traceback" not in err, err[-3000:]
    assert len(rows(short / "train.csv")) == n - 2      # left as it was

    rc, err = res["garbled"]
    assert rc == 0 and "config.yaml does not read" in err and "Traceback" not in err, err[-3000:]
    assert json.loads((garbled / "summary.json").read_text())["finished"]
    assert "gamma: 0.995" in (garbled / "config.yaml").read_text()     # rewritten from the checkpoint
    rc, err = res["lr"]
    assert rc == 2 and "algo.lr: 0.0003 in the run dir, 0.001 now" in err, err[-3000:]
