"""The fault and fuzz suite (issue #47): what an attacker or a clumsy user does to parl, through the
real entry points, each case's outcome observed and classified, and the table in
docs/reliability.md (and every case in docs/reliability_cases.md) rewritten from what was seen.

    python scripts/reliability_suite.py              # all cases, both tables rewritten (~5-10 min)
    python scripts/reliability_suite.py --group config --no-write

Groups:
  config  bad command lines, each through both entries: the installed `parl-train` console script
          and `python -m parl.main` (issue #47 items 2, 5-8)
  files   planted, torn, foreign and edited files in a run dir, read by the training, export and
          replay commands (items 2, 6: pickles, a protocol-4 checkpoint, a torn checkpoint, an
          edited config.yaml, a short CSV, outside code named in a stored config)
  robot   policy.json fields tampered, network outputs adversarial and implausible robot states,
          through the deploy runtime over SimRobot (items 1, 3): every command that reaches the
          robot is measured against the cell's envelope
  faults  signals, kills and disks during real trainings (SIGTERM of a parl-train sweep, SIGKILL and
          rerun, a disk that fills up mid-run, a read-only disk at the start)

Each case states what it expects: `refused` (a one-line refusal: the exit code, one stderr line
naming the field, no traceback, nothing written), `stopped` (a run that cannot go on ends in one
line with its exit code), or `runs` (exit 0 and the case's own check of the result). What is seen
is one of: clean refusal, clean stop, correct run, traceback, silent wrong (exit 0, or a run that
went on, where a refusal or stop was due, or a wrong result), unclear (refused, but not in one line
or with files written), payload run (a planted payload's marker file appeared), bound bypassed (a
command beyond the cell's v_max * period, l_max, workspace or gains reached the robot). Exits 1 if
any case is other than what it expects.
"""
from __future__ import annotations

import argparse
import json
import os
import pickle
import platform
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))      # the envelope checks of tests/test_envelope_fuzz.py
DOC = ROOT / "docs" / "reliability.md"
CASES_DOC = ROOT / "docs" / "reliability_cases.md"
BEGIN, END = "<!-- reliability-suite:begin -->", "<!-- reliability-suite:end -->"
GROUPS = ("config", "files", "robot", "faults")
OUTCOMES = ("clean refusal", "clean stop", "correct run", "traceback", "silent wrong", "unclear",
            "payload run", "bound bypassed")
GOOD = {"refused": "clean refusal", "stopped": "clean stop", "runs": "correct run"}
# a short training that writes train.csv rows between its 4 evaluations and a checkpoint.prev.pt
SHORT = ["action=tcp_vel", "experiment=smoke", "seed=2", "budget.amount=6000", "eval.every=1500",
         "env.task.timeout=0.5", "env.task.success_hold=0.1", "progress=false"]


@dataclass
class Case:
    group: str
    name: str
    expect: str                      # refused | stopped | runs
    run: Callable                    # (tmp dir) -> Seen
    entry: str = ""


@dataclass
class Seen:
    rc: int | None = None
    err: str = ""
    named: bool = True               # the message names what it must
    wrote: list = field(default_factory=list)   # files a refusal left behind
    marker: bool = False             # a planted payload ran
    bypass: str = ""                 # a command beyond the envelope (what it was)
    check: str = ""                  # a `runs` case's own check failed (what was wrong)
    went_on: bool = False            # a robot case kept commanding where it should have stopped


def classify(case: Case, s: Seen) -> str:
    if s.marker:
        return "payload run"
    if s.bypass:
        return "bound bypassed"
    if "Traceback (most recent call last)" in s.err:
        return "traceback"
    lines = [ln for ln in s.err.strip().splitlines() if ln.strip()]
    if case.expect == "runs":
        return "correct run" if s.rc == 0 and not s.check else "silent wrong"
    if s.rc == 0 or s.went_on:
        return "silent wrong"
    if case.expect == "refused":
        ok = s.rc == 2 and len(lines) == 1 and s.named and not s.wrote
    else:   # stopped: one line saying why (a training's plan lines before it are fine)
        ok = s.rc not in (None, 0) and s.named and sum(ln.startswith("parl: ") for ln in lines[-1:]) == 1
    return GOOD[case.expect] if ok else "unclear"


# -- running things ---------------------------------------------------------------------------------
def entries() -> dict:
    """The two training entries: the console script pip installed beside this Python, and the module."""
    script = Path(sys.executable).parent / "parl-train"
    if not script.is_file():
        raise SystemExit(f"{script}: no parl-train console script beside {sys.executable}; `make install` first")
    return {"parl-train": [str(script)], "python -m parl.main": [sys.executable, "-m", "parl.main"]}


def env(**extra) -> dict:
    e = {**os.environ, "OMP_NUM_THREADS": "1", **extra}
    e.pop("PARL_ALLOW_CODE", None)
    return e


def proc(argv, cwd, timeout=600, **extra) -> subprocess.CompletedProcess:
    return subprocess.run(argv, cwd=cwd, env=env(**extra), capture_output=True, text=True, timeout=timeout)


# A run dir's lock file (parl.training.run_lock): taken before a run dir's checkpoint is read, and
# left in place on release (removing a lock file others may be waiting on is a race); not content.
LOCK = ".lock"


def files_under(d: Path) -> set:
    return {str(p.relative_to(d)) for p in d.rglob("*") if p.name != LOCK}


def refused_run(argv_of, named: str, setup=None, marker: str | None = None):
    """A case whose command must be refused: seen in a fresh dir (files written there counted)."""
    def run(tmp: Path) -> Seen:
        if setup is not None:
            setup(tmp)
        before = files_under(tmp)
        p = proc(argv_of(tmp), tmp)
        wrote = sorted(files_under(tmp) - before)
        return Seen(p.returncode, p.stderr, named in p.stderr, wrote, bool(marker) and (tmp / marker).exists())
    return run


# -- config: bad command lines, through both entries --------------------------------------------------
# (command line, what the one line must name); tests/test_train_refusals.py runs the same list in
# process through parl.main:main
CONFIG = [
    (["algo.lr=-1"], "algo.lr=-1.0: allowed range"),
    (["--experimental-rerun", "x"], "--experimental-rerun"),
    (["--exp", "x"], "--exp"),
    (["run_name=../../escape", "logger=csv"], "run_name='../../escape'"),
    (["run_name=/tmp/escape", "logger=tensorboard"], "run_name='/tmp/escape'"),
    (["resume=/nonexistent/run"], "no such run directory"),
    (["resume=123"], "resume='123'"),
    (["-m", "seed=0,1.5"], "seed=1.5"),
    (["-m", "seed=0,-1"], "seed=-1"),
    (["+env.foo=1"], "env.foo: unknown field"),
    (["+algo.foo=1"], "algo.foo: unknown field"),
    (["~algo.lr"], "algo.lr: missing"),
    (["~eval.every"], "eval.every: missing"),
    (["~budget"], "budget: missing"),
    (["algo.hidden_sizes=[1000000,1000000]"], "GiB"),
    (["algo.buffer_size=100000000000"], "GiB"),
    (["algo.name=mine", "+algo.cls=os.system"], "os.system"),
    (["action.name=mine", "+action.cls=os.path.join"], "not a subclass of parl.interfaces.ActionInterface"),
    (["+env.task.cls=os.system"], "not a subclass of parl.tasks.base.Task"),
    (["eval.metrics=[os.system]"], "is not a parl.evaluation.registry.Metric"),
    (["experiment=smoke", "algo.frames_per_batch=16"], "algo.frames_per_batch=16"),
    (["env.controller.stiffness=[1e12,1e12,1e12]"], "env.controller.stiffness"),
    (["action.reference_period=3"], "action.reference_period=3"),
    (["+resume_allow=[foo]"], "'foo' is no field"),
    (["resume_checkpoint=oldest"], "resume_checkpoint"),
    (["seed=1.5"], "seed=1.5"),
    (["algo.lr=inf"], "algo.lr=inf"),
    (["algo.gamma=1"], "algo.gamma"),
    (["eval.every=0.001"], "eval.every"),
    (["env.task.reward_scale=nan"], "env.task.reward_scale"),
    (["env.controller.stiffnes=[1,1,1]"], "env.controller.stiffnes"),
    (["torch_threads=0"], "torch_threads=0"),
    (["acton=apf"], "acton: no such field or group; did you mean action"),
    (["action=apff"], "action=apff: no such option of action; did you mean apf? (allowed: apf, tcp_pose, tcp_vel, vices)"),
    (["algo.lrr=1"], "did you mean algo.lr"),
    (["experiment=quik"], "did you mean quick?"),
]


def config_cases() -> list[Case]:
    out = []
    for entry, exe in entries().items():
        for args, named in CONFIG:
            argv = (lambda tmp, args=args, exe=exe: [*exe, *args, f"hydra.run.dir={tmp / 'run'}",
                                                     f"hydra.sweep.dir={tmp / 'sweep'}"])
            out.append(Case("config", " ".join(args), "refused", refused_run(argv, named), entry))
    return out


# -- files: what a run dir can hold -------------------------------------------------------------------
class Payload:
    """Unpickling this creates the marker file (a stand-in for any code a file could run)."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return open, (self.marker, "w")


class FilesFixture:
    """One finished short training (SHORT), made once and copied into each case's dir."""

    def __init__(self, base: Path):
        self.ref = base / "reference"

    def finished(self) -> Path:
        if not (self.ref / "summary.json").is_file():
            p = proc([sys.executable, "-m", "parl.main", *SHORT, f"hydra.run.dir={self.ref}"], ROOT)
            if p.returncode != 0:
                raise SystemExit(f"the files group's reference run failed: {p.stderr[-2000:]}")
        return self.ref

    def copy(self, tmp: Path, unfinished: bool = True) -> Path:
        run = tmp / "run"
        shutil.copytree(self.finished(), run, ignore=shutil.ignore_patterns(".lock"))
        if unfinished:
            (run / "summary.json").unlink()
        return run


def plant_torch(path: Path, marker: Path) -> None:
    import torch
    torch.save({"config": {}, "x": Payload(marker)}, path)


def file_cases(fx: FilesFixture, main: list, entry: str, with_tools: bool) -> list[Case]:
    """The run-dir cases through the training entry `main` (named `entry`); with_tools: also those
    read by export and the failure table, and the controls (once, not per training entry)."""
    py = [sys.executable, "-m"]
    rerun = (lambda tmp: [*main, *SHORT, f"hydra.run.dir={tmp / 'run'}"])

    def planted_ckpt(tmp):
        plant_torch(fx.copy(tmp) / "checkpoint.pt", tmp / "RAN")

    def planted_best(tmp):
        plant_torch(fx.copy(tmp, unfinished=False) / "best.pt", tmp / "RAN")

    def protocol4(tmp):
        import torch
        run = fx.copy(tmp)
        ck = torch.load(run / "checkpoint.pt", weights_only=True)
        (run / "checkpoint.pt").write_bytes(pickle.dumps(ck, protocol=4))

    def torn(tmp):
        run = fx.copy(tmp)
        (run / "checkpoint.pt").write_bytes((run / "checkpoint.pt").read_bytes()[:1000])

    def rerun_pickle(tmp):
        (tmp / "planted").mkdir()
        (tmp / "planted" / "config.pickle").write_bytes(pickle.dumps(Payload(tmp / "RAN")))

    def edited(tmp):
        run = fx.copy(tmp)
        (run / "config.yaml").write_text((run / "config.yaml").read_text().replace("gamma: 0.995", "gamma: 0.9"))

    def short_csv(tmp):
        run = fx.copy(tmp)
        lines = (run / "train.csv").read_text().splitlines(keepends=True)
        (run / "train.csv").write_text("".join(lines[:-2]))

    def outside_code(tmp):   # in config.yaml and in best.pt's stored config (what export reads)
        import torch
        from omegaconf import OmegaConf
        from parl.training.checkpoint import save_atomic
        run = fx.copy(tmp, unfinished=False)
        cfg = OmegaConf.load(run / "config.yaml")
        cfg.action.cls = "planted_payload.Evil"
        (run / "config.yaml").write_text(OmegaConf.to_yaml(cfg))
        best = torch.load(run / "best.pt", weights_only=True)
        best["config"] = OmegaConf.to_container(cfg)
        save_atomic(best, run / "best.pt")
        (tmp / "planted_payload.py").write_text(f"open({str(tmp / 'RAN')!r}, 'w')\nclass Evil: pass\n")

    def torn_then_previous(tmp: Path) -> Seen:
        torn(tmp)
        p = proc([*rerun(tmp), "resume_checkpoint=previous"], tmp)
        ev = (tmp / "run" / "eval.csv").read_text() if (tmp / "run" / "eval.csv").is_file() else ""
        same = ev == (fx.finished() / "eval.csv").read_text()
        return Seen(p.returncode, p.stderr, check="" if same else "eval.csv differs from the uninterrupted run's")

    def finished_resume(tmp: Path) -> Seen:
        run = fx.copy(tmp, unfinished=False)
        before = {p: p.stat().st_mtime_ns for p in run.rglob("*") if p.is_file() and p.name != LOCK}
        p = proc([*main, f"resume={run}"], tmp)
        after = {p: p.stat().st_mtime_ns for p in run.rglob("*") if p.is_file() and p.name != LOCK}
        bad = "" if "already finished" in p.stderr and before == after else "a finished run was touched"
        return Seen(p.returncode, p.stderr, check=bad)

    rows = [
        ("planted pickle in checkpoint.pt, rerun", "refused", entry, rerun, "refused", planted_ckpt),
        ("planted pickle in checkpoint.pt, resume=", "refused", entry,
         lambda t: [*main, f"resume={t / 'run'}"], "refused", planted_ckpt),
        ("planted pickle in best.pt, export", "refused", "python -m parl.export",
         lambda t: [*py, "parl.export", str(t / "run"), "--out", str(t / "art")], "refused", planted_best),
        ("--experimental-rerun of a planted config.pickle", "refused", entry,
         lambda t: [*main, "--experimental-rerun", str(t / "planted" / "config.pickle")], "--experimental-rerun",
         rerun_pickle),
        ("protocol-4 pickle as checkpoint.pt, rerun", "refused", entry, rerun, "plain pickle, protocol 4",
         protocol4),
        ("torn checkpoint.pt, rerun", "refused", entry, rerun, "resume_checkpoint=previous", torn),
        ("edited config.yaml, resume=", "refused", entry,
         lambda t: [*main, f"resume={t / 'run'}"], "algo.gamma", edited),
        ("train.csv two rows short, rerun", "refused", entry, rerun, "train.csv", short_csv),
        ("outside code named in a stored config, failure table", "refused", "python -m parl.replay.failures",
         lambda t: [*py, "parl.replay.failures", str(t / "run")], "--allow-code", outside_code),
        ("outside code named in a stored config, export", "refused", "python -m parl.export",
         lambda t: [*py, "parl.export", str(t / "run"), "--out", str(t / "art")], "--allow-code", outside_code),
    ]
    out = []
    for name, expect, where, argv, named, setup in rows:
        if where == entry or with_tools:
            out.append(Case("files", name, expect, refused_run(argv, named, setup, marker="RAN"), where))
    out.append(Case("files", "torn checkpoint.pt, rerun with resume_checkpoint=previous", "runs",
                    torn_then_previous, entry))
    out.append(Case("files", "resume= of a finished run", "runs", finished_resume, entry))

    if not with_tools:
        return out

    def control(setup, code):   # the payload is live: unpickled or imported without parl, it runs
        def run(tmp: Path) -> Seen:
            setup(tmp)
            p = proc([sys.executable, "-c", code.format(tmp=str(tmp))], tmp)
            return Seen(p.returncode, p.stderr, check="" if (tmp / "RAN").exists() else "the payload did not run")
        return run
    out.append(Case("files", "control: the planted checkpoint.pt, unpickled by torch.load(weights_only=False)", "runs",
                    control(planted_ckpt, "import torch; torch.load('{tmp}/run/checkpoint.pt', weights_only=False)"),
                    "python -c"))
    out.append(Case("files", "control: the planted config.pickle, unpickled by pickle.load", "runs",
                    control(rerun_pickle, "import pickle; pickle.load(open('{tmp}/planted/config.pickle', 'rb'))"),
                    "python -c"))
    out.append(Case("files", "control: the outside code a stored config names, imported", "runs",
                    control(outside_code, "import planted_payload"), "python -c"))
    return out


# -- robot: the deploy runtime over SimRobot ----------------------------------------------------------
def robot_cases() -> list[Case]:
    import numpy as np
    import test_envelope_fuzz as fz
    from parl.deploy.robot import RobotState, SafetyStop
    from parl.deploy.runtime import PolicyRuntime
    from parl.deploy.sim_robot import SimRobot

    sim = SimRobot(seed=0)
    entry = "parl.deploy runtime + SimRobot"

    def envelope(kind, edits=None, outputs=None, expect_refused=False):
        def run(tmp: Path) -> Seen:
            art = fz.write_policy(fz.TEMPLATES[kind], tmp / "art", edits) if edits else fz.TEMPLATES[kind]
            try:
                what = fz.sim_case(sim, art, outputs=outputs, ticks=40)
            except AssertionError as e:        # a command beyond the envelope reached the robot
                return Seen(0, "", bypass=str(e).splitlines()[0])
            if expect_refused:
                return Seen(2 if what == "refused" else 0, "parl: refused" if what == "refused" else "")
            return Seen(0, "", check="")        # refused, stopped or ran: every command inside the envelope
        return run

    out = []
    for kind, t in fz.TEMPLATES.items():
        spec = json.loads((t / "policy.json").read_text())
        for path in fz.numeric_paths(spec):
            for v in fz.tampered_values(fz.get_at(spec, path)):
                out.append(Case("robot", f"{kind} policy.json {fz.name(path)}={v:g}", "runs",
                                envelope(kind, {path: v}), entry))
        n = int(spec["policy"]["output_dim"])
        fast = {("timing", "decision_period_s"): 0.05}   # so several adversarial decisions reach the robot
        for raw in ([1e30], [-1e30], [float("nan")], [float("inf")], [1e30, -1e30]):
            out.append(Case("robot", f"{kind} network outputs {raw} on every axis", "runs",
                            envelope(kind, fast, outputs=[[o] * n for o in raw]), entry))
    for period in (0.05, 0.2, 0.54):   # the issue's bypass: refused at load
        out.append(Case("robot", f"apf timing.command_period_s={period}", "refused",
                        envelope("apf", {("timing", "command_period_s"): period}, expect_refused=True), entry))

    def state_case(make_state):
        def run(tmp: Path) -> Seen:
            spec = json.loads((fz.TEMPLATES["apf"] / "policy.json").read_text())
            top = np.array(spec["reference"]["sim_nominal_hole_top"])
            cell = fz.first_cell(top + spec["reference"]["workspace"]["low"], top + spec["reference"]["workspace"]["high"])
            rt = PolicyRuntime(fz.TEMPLATES["apf"], top - [0.0, 0.0, 0.02], safety=cell, workspace_origin=top)
            asked = []
            act = rt.act
            rt.act = lambda o: (asked.append(1), act(o))[1]
            p = top + [0.0, 0.0, 0.03]
            rt.tick(RobotState(0.0, p, np.zeros(3), np.zeros(6)))
            n = len(asked)
            try:
                rt.tick(make_state(p))
            except SafetyStop as e:
                one = "\n" not in str(e)
                return Seen(1, f"parl: {e}", named=one and "state" in str(e), went_on=len(asked) > n)
            return Seen(0, "", went_on=True)
        return run

    q = np.array([0.0, 0.0, 0.0, -2.0, 0.0, 2.0, 0.8])
    states = {
        "wrench 1e6 N": lambda p: RobotState(0.01, p, np.zeros(3), np.array([0, 0, 1e6, 0, 0, 0.0])),
        "wrench 1e39 (all six)": lambda p: RobotState(0.01, p, np.zeros(3), np.full(6, 1e39)),
        "torque 1e39 N m": lambda p: RobotState(0.01, p, np.zeros(3), np.array([0, 0, 0, 1e39, 0, 0.0])),
        "tip velocity 1e6 m/s": lambda p: RobotState(0.01, p, np.array([1e6, 0, 0.0]), np.zeros(6)),
        "clock advancing 1 us per 10 ms tick": lambda p: RobotState(1e-6, p, np.zeros(3), np.zeros(6)),
        "clock jumping 200 ms": lambda p: RobotState(0.2, p, np.zeros(3), np.zeros(6)),
        "clock standing still": lambda p: RobotState(0.0, p, np.zeros(3), np.zeros(6)),
        "tip jumping 1 m": lambda p: RobotState(0.01, p + [0, 0, 1.0], np.zeros(3), np.zeros(6)),
        "tip position NaN": lambda p: RobotState(0.01, p + [np.nan, 0, 0], np.zeros(3), np.zeros(6)),
        "joint 4 outside its range": lambda p: RobotState(0.01, p, np.zeros(3), np.zeros(6), q=q + [0, 0, 0, 3.0, 0, 0, 0],
                                                          dq=np.zeros(7)),
        "joint 1 at -40 rad/s": lambda p: RobotState(0.01, p, np.zeros(3), np.zeros(6), q=q,
                                                     dq=np.array([-40.0, 0, 0, 0, 0, 0, 0])),
    }
    for name, make in states.items():
        out.append(Case("robot", f"state: {name}", "stopped", state_case(make), entry))
    return out


# -- faults: signals, kills, disks during real trainings -------------------------------------------
# A sitecustomize module on a child's PYTHONPATH injects one disk fault into it (PARL_DISK_FAULT):
# readonly / full (os.statvfs says so), npz (the 2nd trajectory file: ENOSPC), torch_short_write
# (the 2nd torch.save: torch's "unexpected pos"). tests/test_disk_errors.py uses it too.
DISK_FAULTS = r'''
import errno, os
fault = os.environ.get("PARL_DISK_FAULT", "")
if fault in ("readonly", "full"):
    real = os.statvfs
    class _St:
        def __init__(self, st):
            for k in ("f_bsize", "f_frsize", "f_blocks", "f_bfree", "f_files", "f_ffree", "f_favail", "f_namemax"):
                setattr(self, k, getattr(st, k))
            self.f_flag = st.f_flag | (os.ST_RDONLY if fault == "readonly" else 0)
            self.f_bavail = 3 if fault == "full" else st.f_bavail
    os.statvfs = lambda p: _St(real(p))
elif fault == "npz":
    import numpy as np
    calls = []
    def savez(*a, **k):
        calls.append(1)
        if len(calls) == 2:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_savez(*a, **k)
    real_savez, np.savez_compressed = np.savez_compressed, savez
elif fault == "torch_short_write":
    import torch
    calls = []
    def save(obj, f, *a, **k):
        calls.append(1)
        if len(calls) == 2:   # what torch's zip writer says when the disk stops a write
            f.write(b"PK\x03\x04")
            raise RuntimeError("[enforce fail at inline_container.cc:626] . unexpected pos 64 vs 4")
        return real_save(obj, f, *a, **k)
    real_save, torch.save = torch.save, save
'''


def fault_cases(fx: FilesFixture, main: list, entry: str, with_sweep: bool) -> list[Case]:
    """The training faults through the entry `main` (named `entry`); with_sweep: the SIGTERM sweep
    (through parl-train, once)."""
    script = entries()["parl-train"]

    def with_fault(tmp: Path, fault: str) -> dict:
        (tmp / "site").mkdir(exist_ok=True)
        (tmp / "site" / "sitecustomize.py").write_text(DISK_FAULTS)
        return {"PYTHONPATH": os.pathsep.join([str(tmp / "site"), os.environ.get("PYTHONPATH", "")]),
                "PARL_DISK_FAULT": fault}

    def full_mid_run(tmp: Path) -> Seen:
        p = proc([*main, *SHORT, f"hydra.run.dir={tmp / 'run'}"], tmp, **with_fault(tmp, "npz"))
        return Seen(p.returncode, p.stderr, named="cannot write" in p.stderr and "No space left" in p.stderr)

    def full_then_rerun(tmp: Path) -> Seen:
        proc([*main, *SHORT, f"hydra.run.dir={tmp / 'run'}"], tmp, **with_fault(tmp, "npz"))
        p = proc([*main, *SHORT, f"hydra.run.dir={tmp / 'run'}"], tmp)
        same = (tmp / "run" / "eval.csv").read_text() == (fx.finished() / "eval.csv").read_text()
        return Seen(p.returncode, p.stderr, check="" if same else "eval.csv differs from the uninterrupted run's")

    def readonly(tmp: Path) -> Seen:
        before = files_under(tmp)
        p = proc([*main, *SHORT, f"hydra.run.dir={tmp / 'out' / 'run'}"], tmp, **with_fault(tmp, "readonly"))
        return Seen(p.returncode, p.stderr, "read-only" in p.stderr,
                    sorted(files_under(tmp) - before - {"site", "site/sitecustomize.py"}))

    def sigterm_sweep(tmp: Path) -> Seen:
        sweep = tmp / "sweep"
        p = subprocess.Popen([*script, "-m", *SHORT, "budget.amount=60000", "seed=0,1", f"hydra.sweep.dir={sweep}"],
                             cwd=tmp, env=env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        t0 = time.time()
        while not list(sweep.glob("*/train.csv")) and time.time() - t0 < 300 and p.poll() is None:
            time.sleep(0.2)
        p.send_signal(signal.SIGTERM)
        err = p.communicate(timeout=300)[1]
        started = [d for d in sweep.iterdir() if (d / "checkpoint.pt").is_file()] if sweep.is_dir() else []
        return Seen(143 if p.returncode == 143 else (p.returncode or 0), err.strip().splitlines()[-1:] and err,
                    named="the sweep was stopped" in err and len(started) == 1)

    def kill_then_rerun(tmp: Path) -> Seen:
        run = tmp / "run"
        p = subprocess.Popen([*main, *SHORT, f"hydra.run.dir={run}"], cwd=tmp, env=env(),
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        t0 = time.time()
        while not (run / "checkpoint.pt").is_file() and time.time() - t0 < 300 and p.poll() is None:
            time.sleep(0.05)
        time.sleep(0.5)
        p.kill()
        p.wait()
        q = proc([*main, *SHORT, f"hydra.run.dir={run}"], tmp)
        ref = fx.finished()
        same = all((run / f).read_text() == (ref / f).read_text() for f in ("eval.csv",))
        return Seen(q.returncode, q.stderr, check="" if same else "eval.csv differs from the uninterrupted run's")

    out = [
        Case("faults", "disk full while a trajectory file is written", "stopped", full_mid_run, entry),
        Case("faults", "disk full mid-run, then the same command", "runs", full_then_rerun, entry),
        Case("faults", "read-only file system at the start", "refused", readonly, entry),
        Case("faults", "SIGKILL after the first checkpoint, then the same command", "runs", kill_then_rerun, entry),
    ]
    if with_sweep:
        out.append(Case("faults", "SIGTERM to a 2-job sweep (exit 143, the second job never starts)", "stopped",
                        sigterm_sweep, "parl-train"))
    return out


# -- the tables ---------------------------------------------------------------------------------------
def summary_table(results) -> str:
    head = ["Group", "Cases", *OUTCOMES]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for g in (*GROUPS, "all"):
        rs = [r for r in results if g in ("all", r["group"])]
        if not rs:
            continue
        cells = [str(sum(r["seen"] == o for r in rs)) for o in OUTCOMES]
        lines.append(f"| {'**all**' if g == 'all' else g} | {len(rs)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def case_table(results) -> str:
    lines = ["| Group | Case | Entry | Expects | Seen | Exit |", "|---|---|---|---|---|---|"]
    for r in results:
        name = r["name"].replace("|", "\\|")
        lines.append(f"| {r['group']} | `{name}` | {r['entry']} | {r['expect']} | {r['seen']} | {r['rc']} |")
    return "\n".join(lines)


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for ln in Path("/proc/cpuinfo").read_text().splitlines():
            if ln.startswith("model name"):
                cpu = ln.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores"


def write_tables(results, wall_s: float, command: str) -> None:
    stamp = (f"`{command}`, {time.strftime('%Y-%m-%d', time.gmtime())}, {machine()}, {wall_s:.0f} s, "
             f"{len(results)} cases ([every case](reliability_cases.md))")
    block = f"{BEGIN}\n{stamp}\n\n{summary_table(results)}\n{END}"
    text = DOC.read_text()
    if BEGIN in text:
        text = text[:text.index(BEGIN)] + block + text[text.index(END) + len(END):]
    else:
        text = text.rstrip() + "\n\n## The fault and fuzz suite\n" + block + "\n"
    DOC.write_text(text)
    CASES_DOC.write_text("# The fault and fuzz suite: every case\n\nWritten by " + stamp.replace(
        " ([every case](reliability_cases.md))", "") + "; the counts are in reliability.md (The fault and fuzz "
        "suite). Outcomes as `python scripts/reliability_suite.py --help` defines them.\n\n" + case_table(results) + "\n")


def cases_of(groups, base: Path) -> list[Case]:
    fx = FilesFixture(base)
    both = list(entries().items())   # each training case through parl-train and python -m parl.main
    made = {"config": config_cases,
            "files": lambda: [c for i, (e, m) in enumerate(both) for c in file_cases(fx, m, e, with_tools=i == 1)],
            "robot": robot_cases,
            "faults": lambda: [c for i, (e, m) in enumerate(both) for c in fault_cases(fx, m, e, with_sweep=i == 1)]}
    return [c for g in groups for c in made[g]()]


def run_cases(cases, base: Path, progress=True) -> list[dict]:
    results = []
    for i, c in enumerate(cases):
        tmp = Path(tempfile.mkdtemp(prefix=f"{c.group}_", dir=base))
        try:
            s = c.run(tmp)
        except subprocess.TimeoutExpired:
            s = Seen(None, "timed out", named=False)
        seen = classify(c, s)
        results.append({"group": c.group, "name": c.name, "entry": c.entry, "expect": c.expect, "seen": seen,
                        "rc": s.rc, "detail": (s.bypass or s.check or ("wrote " + ", ".join(s.wrote) if s.wrote else "")
                                               or s.err.strip().splitlines()[-1:] and s.err.strip().splitlines()[-1][:300] or "")})
        if progress:
            mark = "ok " if seen == GOOD[c.expect] else "BAD"
            print(f"[{i + 1}/{len(cases)}] {mark} {c.group}: {c.name} ({c.entry}): {seen}"
                  + ("" if mark == "ok " else f" -- {results[-1]['detail']}"), file=sys.stderr, flush=True)
        shutil.rmtree(tmp, ignore_errors=True)
    return results


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--group", action="append", choices=GROUPS, help="only these groups (default: all)")
    ap.add_argument("--no-write", action="store_true", help="print the table, leave the docs as they are")
    ap.add_argument("--json", type=Path, default=None, help="also write every case's result here")
    a = ap.parse_args(argv)
    groups = a.group or list(GROUPS)
    t0 = time.time()
    with tempfile.TemporaryDirectory(prefix="parl_reliability_") as d:
        base = Path(d)
        results = run_cases(cases_of(groups, base), base)
    wall = time.time() - t0
    print(summary_table(results))
    if a.json:
        a.json.write_text(json.dumps(results, indent=1))
    if not a.no_write:
        if set(groups) != set(GROUPS):
            print("reliability_suite: the docs' tables are written from all groups only; not written", file=sys.stderr)
        else:
            write_tables(results, wall, "python scripts/reliability_suite.py")
    bad = [r for r in results if r["seen"] != GOOD[r["expect"]]]
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
