"""Every config field typed and ranged (issue #34, item 3): one table of bad command lines, each
refused before anything is written, with one line naming the key, the value and what is allowed.

Every row goes through parl.config.check_command_line, the function `python -m parl.main` runs
before Hydra creates a dir; CLI_ROWS also through the real CLI (subprocesses started together:
each costs an interpreter start and parl's imports), which must exit 2 with that one line on
stderr, no traceback, and no run dir.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from parl.config import check_command_line

ROOT = Path(__file__).resolve().parents[1]
BASE = ["experiment=smoke"]

# (overrides, what the one error line must contain: the key, the value as given, what is allowed)
TABLE = [
    # hangs or silently does nothing
    (["eval.every=0.001"], ["eval.every=0.001", "expected int"]),
    (["eval.every=5"], ["eval.every=5", ">= one apf decision", "physics_steps"]),
    (["algo.batch_size=64", "algo.buffer_size=32"], ["algo.buffer_size=32", ">= algo.batch_size=64"]),
    (["env.task.reward_scale=nan"], ["reward_scale=nan", "allowed range"]),
    # wrong types (ended in tracebacks inside validate, or passed and crashed after writing)
    (["algo.lr=abc"], ["algo.lr='abc'", "expected float"]),
    (["algo.hidden_sizes=32"], ["algo.hidden_sizes=32", "expected List[int]"]),
    (["eval.grid_mm=5"], ["eval.grid_mm=5", "expected List[float]"]),
    (["algo.gamma=abc"], ["algo.gamma='abc'", "expected float"]),
    (["algo.batch_size=abc"], ["algo.batch_size='abc'", "expected int"]),
    (["eval.trials=abc"], ["eval.trials='abc'", "expected int"]),
    (["budget.amount=abc"], ["budget.amount='abc'", "expected int"]),
    (["checkpoint_every_s=abc"], ["checkpoint_every_s='abc'", "expected float"]),
    (["eval.at_start=maybe"], ["eval.at_start='maybe'", "expected bool"]),
    (["algo.critic_layer_norm=maybe"], ["algo.critic_layer_norm='maybe'", "expected bool"]),
    (["action.decision_period=abc"], ["action.decision_period='abc'", "expected float"]),
    (["env.task.timeout=abc"], ["env.task.timeout='abc'", "expected float"]),
    (["algo.lr=inf"], ["algo.lr=inf", "allowed range (0, 1]"]),
    (["eval.save_trajectory_hz=0"], ["eval.save_trajectory_hz=0", "allowed range (0, 1000]"]),
    (["seed=abc"], ["seed='abc'", "expected int"]),
    (["torch_threads=0"], ["torch_threads=0", "allowed range [1, 1024]"]),
    # unknown keys, `+`-added ones included
    (["+algo.foo=1"], ["algo.foo", "unknown field of algo", "allowed fields: name, cls"]),
    (["+eval.evry=5"], ["eval.evry", "unknown field of eval", "every"]),
    (["+budget.amout=5"], ["budget.amout", "unknown field of budget", "amount"]),
    (["+logger.foo=1"], ["logger.foo", "unknown field of logger"]),
    (["+foo=1"], ["foo: unknown field", "allowed fields: seed"]),
    (["+action.foo=1"], ["action.foo: unknown field of action.name=apf"]),
    (["+env.controller.stiffnes=[1,2,3]"], ["env.controller.stiffnes: unknown field"]),
    # nonsensical values that passed unexamined
    (["seed=1.5"], ["seed=1.5", "expected int"]),
    (["seed=-1"], ["seed=-1", "allowed range [0, 4294967295]"]),
    (["eval.trials=1.5"], ["eval.trials=1.5", "expected int"]),
    (["eval.seed=2.5"], ["eval.seed=2.5", "expected int"]),
    (["env.task.success_bonus=inf"], ["success_bonus=inf", "allowed range"]),
    (["env.task.reward_sharpness=-45"], ["reward_sharpness=-45", "allowed range"]),
    (["env.task.workspace_margin_xy=-0.1"], ["workspace_margin_xy=-0.1", "allowed range"]),
    (["env.task.workspace_above_start=-0.01"], ["workspace_above_start=-0.01", "allowed range"]),
    (["env.obs_scale.force=inf"], ["env.obs_scale.force=inf", "allowed range (0, inf)"]),
    (["action.velocity_gain=nan"], ["action.velocity_gain=nan", "allowed range (0, inf) (finite)"]),
    (["action.num_gaussians=1.5"], ["action.num_gaussians=1.5", "expected int"]),
    (["algo.hidden_sizes=[32,0]"], ["algo.hidden_sizes[1]=0", "allowed range"]),
    (["algo.num_envs=1.5"], ["algo.num_envs=1.5", "expected int"]),
    (["algo.tau=0"], ["algo.tau=0", "allowed range (0, 1]"]),
    (["algo.warmup_fraction=1.5"], ["algo.warmup_fraction=1.5", "allowed range [0, 1)"]),
    (["checkpoint_every_s=-1"], ["checkpoint_every_s=-1", "allowed range [0, inf)"]),
    (["resume_allow=5"], ["resume_allow=5", "expected List[str]"]),
]
# rows that also run through the real CLI (single runs, and one multirun whose second job is bad)
CLI_ROWS = [0, 4, 22]   # a hang, a type error, an unknown key (every row runs in-process above)
MULTIRUN = (["-m", "seed=0,1.5"], ["seed=1.5", "expected int", "(job"])


def _id(row):
    return " ".join(row[0])


@pytest.mark.parametrize("overrides,expect", TABLE, ids=[_id(r) for r in TABLE])
def test_bad_value_is_refused_naming_key_value_and_range(overrides, expect, tmp_path):
    msg = check_command_line([*BASE, *overrides, f"hydra.run.dir={tmp_path / 'run'}"])
    assert msg is not None, f"{overrides} passed validation"
    assert "\n" not in msg
    for part in expect:
        assert part in msg, (part, msg)
    assert not (tmp_path / "run").exists()


def test_every_row_is_its_own_case():
    assert len({_id(r) for r in TABLE}) == len(TABLE)
    assert check_command_line([*BASE]) is None     # the base itself is valid: each row's override is the cause


def test_the_cli_exits_2_with_one_line_and_no_run_dir(tmp_path):
    procs = []
    for i, (overrides, expect) in [(i, TABLE[i]) for i in CLI_ROWS] + [("multirun", MULTIRUN)]:
        out = tmp_path / f"case_{i}"
        where = f"hydra.sweep.dir={out}" if "-m" in overrides else f"hydra.run.dir={out}"
        p = subprocess.Popen([sys.executable, "-m", "parl.main", *BASE, *overrides, where], cwd=ROOT,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        procs.append((overrides, expect, out, p))
    for overrides, expect, out, p in procs:
        stdout, stderr = p.communicate(timeout=300)
        assert p.returncode == 2, (overrides, stderr[-2000:])
        lines = [ln for ln in stderr.splitlines() if ln.strip()]
        assert len(lines) == 1 and lines[0].startswith("parl: invalid config: "), (overrides, stderr[-2000:])
        for part in expect:
            assert part in lines[0], (part, lines[0])
        assert "Traceback" not in stderr and not stdout.strip()
        assert not out.exists(), f"{overrides}: {out} was created"
