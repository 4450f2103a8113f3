"""A metric from outside parl (tests/external_metric/tip_speed.py) is the fourth plugin kind: the
run config names it (`eval.metrics`, its dotted path), it is imported through the trust check,
computed for every evaluation episode, written to eval.csv, and shown by the report, which imports
it from the run's config.yaml only once allowed. No parl file is touched."""
from __future__ import annotations

import csv
import re
from pathlib import Path

import pytest
from outside_code import run_outside

ROOT = Path(__file__).resolve().parents[1]
EXT = ROOT / "tests" / "external_metric"
NAME = "tip_speed.MAX_TIP_SPEED"


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    d = tmp_path_factory.mktemp("metric")
    run_outside(EXT, "-m", "parl.main", "action=tcp_vel", "experiment=smoke", f"eval.metrics=[{NAME}]", "logger=csv",
                f"hydra.run.dir={d / 'run'}")
    return d / "run"


def test_parl_itself_knows_nothing_of_it():
    assert not [f for f in (ROOT / "parl").rglob("*.py") if "MAX_TIP_SPEED" in f.read_text() or "tip_speed." in f.read_text()]


def test_it_is_a_column_of_eval_csv(run):
    rows = list(csv.DictReader((run / "eval.csv").open()))
    assert rows and all(0.0 < float(r["max_tip_speed"]) < 1.0 for r in rows), rows[:1]
    assert list(rows[0])[-1] == "max_tip_speed"   # after the built-in columns


def test_the_report_shows_it_once_allowed(run, tmp_path):
    refused = run_outside(EXT, "-m", "parl.report", str(run), "--out", str(tmp_path / "refused"), rc=2)
    err = refused.stderr.strip().splitlines()
    assert len(err) == 1 and "eval.metrics" in err[0] and "--allow-code tip_speed" in err[0], refused.stderr
    run_outside(EXT, "-m", "parl.report", str(run), "--out", str(tmp_path / "rep"), "--allow-code", "tip_speed")
    assert "Max tip speed" in (tmp_path / "rep" / "results.md").read_text()


@pytest.mark.parametrize("entry, says", [("nope", "eval.metrics[0]='nope': unknown metric"),
                                         ("tip_speed.NOT_A_METRIC", "is not a parl.evaluation.registry.Metric"),
                                         ("tip_speed.GONE", "cannot import it"),
                                         ("elsewhere.METRIC", "--allow-code elsewhere")])
def test_a_bad_entry_is_refused_naming_it(entry, says, monkeypatch):
    from parl.evaluation.registry import use
    monkeypatch.syspath_prepend(str(EXT))
    monkeypatch.setenv("PARL_ALLOW_CODE", "tip_speed")   # what the user's own command line trusts
    with pytest.raises(ValueError, match=re.escape(says)):
        use([entry])


def test_the_command_line_refuses_a_bad_entry_in_one_line(tmp_path):
    p = run_outside(EXT, "-m", "parl.main", "action=tcp_vel", "experiment=smoke", "eval.metrics=[tip_speed.GONE]",
                    f"hydra.run.dir={tmp_path / 'run'}", rc=2)
    assert "eval.metrics[0]='tip_speed.GONE': cannot import it" in p.stderr and "Traceback" not in p.stderr
    assert not (tmp_path / "run").exists()
