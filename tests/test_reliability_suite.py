"""The fault and fuzz suite (scripts/reliability_suite.py, issue #47 item 5): its classifier tells
every bad outcome apart, a sample of each group comes out clean through the real entry points,
and the committed tables in docs/reliability.md and docs/reliability_cases.md are the suite's
current cases with no traceback, silent wrong, unclear refusal, payload run or bound bypassed
(the whole suite: `make test-long`, or the script itself, which rewrites both tables)."""
from __future__ import annotations

import importlib.util
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("reliability_suite", ROOT / "scripts" / "reliability_suite.py")
rs = importlib.util.module_from_spec(spec)
sys.modules["reliability_suite"] = rs
spec.loader.exec_module(rs)

BAD = ("traceback", "silent wrong", "unclear", "payload run", "bound bypassed")


def _case(expect):
    return rs.Case("config", "x", expect, lambda tmp: None)


@pytest.mark.parametrize("expect,seen,outcome", [
    ("refused", rs.Seen(2, "parl: invalid config: x=1: allowed ..."), "clean refusal"),
    ("refused", rs.Seen(2, "parl: x\nmore"), "unclear"),                         # two lines
    ("refused", rs.Seen(2, "parl: x", named=False), "unclear"),                 # does not name the field
    ("refused", rs.Seen(2, "parl: x", wrote=["run/.hydra"]), "unclear"),        # left a dir behind
    ("refused", rs.Seen(1, "Traceback (most recent call last):\n  ...\nValueError"), "traceback"),
    ("refused", rs.Seen(0, "parl: done"), "silent wrong"),
    ("refused", rs.Seen(2, "parl: x", marker=True), "payload run"),
    ("stopped", rs.Seen(1, "parl: run plan\n  ...\nparl: the run stopped: ..."), "clean stop"),
    ("stopped", rs.Seen(1, "parl: stop", went_on=True), "silent wrong"),        # commanded on after it
    ("runs", rs.Seen(0, ""), "correct run"),
    ("runs", rs.Seen(0, "", check="eval.csv differs"), "silent wrong"),
    ("runs", rs.Seen(0, "", bypass="command 3: equilibrium moved 0.0015 m"), "bound bypassed"),
])
def test_the_classifier_tells_each_outcome_apart(expect, seen, outcome):
    assert rs.classify(_case(expect), seen) == outcome


def _sample(cases, names):
    got = [c for c in cases if c.name in names]
    assert {c.name for c in got} == set(names), sorted(set(names) - {c.name for c in got})
    return got


def test_a_sample_of_each_group_is_clean_through_the_real_entry_points(tmp_path):
    cases = rs.cases_of(rs.GROUPS, tmp_path)
    sample = _sample(cases, [
        "+env.foo=1",                                        # config: through both entries
        "--experimental-rerun of a planted config.pickle",   # files: a payload that never runs, both entries
        "apf timing.command_period_s=0.2", "vices network outputs [1e+30, -1e+30] on every axis",
        "state: clock advancing 1 us per 10 ms tick", "read-only file system at the start"])
    results = rs.run_cases(sample, tmp_path, progress=False)
    assert {r["group"] for r in results} == set(rs.GROUPS)
    assert {r["entry"] for r in results if r["group"] == "config"} == {"parl-train", "python -m parl.main"}
    bad = [r for r in results if r["seen"] != rs.GOOD[r["expect"]]]
    assert not bad, bad


def test_the_committed_tables_are_the_suites_cases_and_all_clean(tmp_path):
    cases = rs.cases_of(rs.GROUPS, tmp_path)
    doc = (ROOT / "docs" / "reliability.md").read_text()
    block = doc[doc.index(rs.BEGIN):doc.index(rs.END)]
    rows = {ln.split("|")[1].strip(" *"): [c.strip() for c in ln.split("|")[2:-1]]
            for ln in block.splitlines() if ln.startswith("| ") and not ln.startswith("| Group")}
    head = [c.strip() for c in next(ln for ln in block.splitlines() if ln.startswith("| Group")).split("|")[1:-1]]
    assert head == ["Group", "Cases", *rs.OUTCOMES]
    for g in rs.GROUPS:
        assert int(rows[g][0]) == sum(c.group == g for c in cases), g
    total = dict(zip(head[1:], map(int, rows["all"])))
    assert total["Cases"] == len(cases) and all(total[o] == 0 for o in BAD), total
    listed = re.findall(r"^\| (\w+) \| `(.*)` \| ([^|]+) \|", (ROOT / "docs" / "reliability_cases.md").read_text(), re.M)
    want = [(c.group, c.name.replace("|", "\\|"), c.entry) for c in cases]
    assert [(g, n, e.strip()) for g, n, e in listed] == want


@pytest.mark.long
def test_the_whole_suite_is_clean(tmp_path):
    results = rs.run_cases(rs.cases_of(rs.GROUPS, tmp_path), tmp_path, progress=False)
    bad = [r for r in results if r["seen"] != rs.GOOD[r["expect"]]]
    assert not bad, bad[:10]
