"""One evaluation schedule (parl.evaluation.schedule.EvalSchedule): the loop's own stepping gives
the count the plan announces and `parl-status` expects, and no other module reads eval.every
(a planted reader is found)."""
from __future__ import annotations

import ast
import random
from pathlib import Path

from parl.evaluation.schedule import EvalSchedule

ROOT = Path(__file__).resolve().parents[1]
# where eval.every may be read: the schedule, and the config's declaration and checks of it
READERS = {"parl/evaluation/schedule.py", "parl/config/validation.py", "parl/config_schema.py"}


def run_loop(s: EvalSchedule, batch: int) -> list[int]:
    """The training loop's stepping (parl.training.loop.Training.after_batch): the progress of each evaluation."""
    done, progress, next_due = ([0] if s.at_start else []), 0, s.first_due
    while progress < s.amount:
        progress += batch
        if s.is_due(progress, next_due):
            done.append(progress)
            next_due = s.next_due(progress)
    return done


def test_the_loop_makes_the_evaluations_the_plan_and_the_status_count():
    rng = random.Random(0)
    for _ in range(2000):
        every = rng.randint(1, 50)
        s = EvalSchedule(every=every, at_start=rng.random() < 0.5, amount=rng.randint(1, 400), episodes=27,
                         episode_max_steps=20_000)
        batch = rng.randint(1, min(every, s.amount))   # parl.config: a batch is never longer than either
        evals = run_loop(s, batch)
        lo, hi = s.held_by(evals[-1], finished=True)
        assert lo <= len(evals) <= hi == s.count, (s, batch, evals)
        if s.amount % every == 0 or batch == 1:   # no last batch can span a multiple and the end
            assert len(evals) == s.count, (s, batch, evals)
        # part-way, exact: the evaluations made by each one's progress
        for k, p in enumerate(evals[:-1]):
            assert s.held_by(p, finished=False) == (k + 1, k + 1), (s, batch, evals, k)


def test_what_one_evaluation_costs():
    s = EvalSchedule.of(5_000_000, 250_000, False, [-50.0, 0.0, 50.0], 3, 20.0)
    assert (s.episodes, s.episode_max_steps, s.max_physics_steps, s.count) == (27, 20_000, 540_000, 20)
    assert s.held_by(5_000_123, finished=True) == (20, 20)
    assert EvalSchedule.of(5_000_100, 250_000, True, [0.0], 1, 2.0).held_by(5_000_200, finished=True) == (21, 22)


def eval_every_reads(path: Path) -> list[int]:
    """Lines of `path` that read an `every` field of a config (attribute or key); a schedule's own
    `every` (`schedule.every`, `self.schedule.every`) is no config read."""
    lines = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Attribute) and node.attr == "every" and isinstance(node.ctx, ast.Load):
            owner = node.value
            if "schedule" not in (getattr(owner, "id", "") or getattr(owner, "attr", "")):
                lines.append(node.lineno)
        elif isinstance(node, ast.Constant) and node.value in ("every", "eval.every"):
            lines.append(node.lineno)
    return lines


def test_only_the_schedule_reads_eval_every():
    found = {}
    for f in sorted((ROOT / "parl").rglob("*.py")):
        rel = f.relative_to(ROOT).as_posix()
        if rel not in READERS and eval_every_reads(f):
            found[rel] = eval_every_reads(f)
    assert found == {}, f"eval.every read outside parl.evaluation.schedule: {found}"


def test_the_reader_check_finds_a_planted_one(tmp_path):
    f = tmp_path / "planted.py"
    f.write_text("def due(cfg, p):\n    return p % cfg.eval.every == 0\n")
    assert eval_every_reads(f) == [2]
    f.write_text("def due(schedule, p):\n    return p % schedule.every == 0\n")
    assert eval_every_reads(f) == []
    f.write_text("def due(cfg, p):\n    return p % cfg['eval']['every'] == 0\n")
    assert eval_every_reads(f) == [2]
