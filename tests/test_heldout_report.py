"""The held-out comparison page (parl.report.heldout) from run dirs written here: conditions are
named from the config alone, every figure comes from the files, and the attribution rows name the
conditions that have not run."""
import json
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from parl.replay.heldout import PICKS
from parl.evaluation.phases import PHASE_METRICS
from parl.report import heldout as R
from parl.report.conditions import condition
from parl.tasks.peg_in_hole.phases import PHASES


def cfg(action, seed, **over):
    bounds = {"apf": ["v_max", "l_max"], "vices": [], "tcp_vel": ["v_max"], "tcp_pose": []}[action]
    lr = 5e-4 if action == "apf" else 3e-4
    c = {"seed": seed, "action": {"name": action, "reference_bounds": over.pop("bounds", bounds)},
         "algo": {"lr": over.pop("lr", lr), "success_value": over.pop("success_value", "absorbing")}}
    assert not over
    return c


@pytest.mark.parametrize("config, name", [
    (cfg("apf", 0), "apf"),
    (cfg("apf", 0, bounds=[]), "apf+workspace only"),
    (cfg("apf", 0, success_value="terminal"), "apf+terminal success"),
    (cfg("apf", 0, lr=1.5e-3), "apf+lr 0.0015"),
    (cfg("vices", 1, bounds=["v_max", "l_max"]), "vices+bounded reference"),
    ({**cfg("apf", 0), "action": {"name": "apf", "reference_bounds": ["v_max", "l_max"], "decision_period": 0.016}},
     "apf+decided at 62.5 Hz"),
    ({**cfg("apf", 0), "action": {"name": "apf", "reference_bounds": ["v_max", "l_max"], "decision_period": 2.0}}, "apf"),
    (cfg("tcp_vel", 1), "tcp_vel"),
])
def test_condition_names_come_from_the_config(config, name):
    assert condition(config) == name


def write_run(root, config, heldout_success, peak, evals=(0.0, 0.5, 1.0, 1.0), touch_time=0.5, task=None,
              phases=tuple(PHASES), touch_velocity=None, last_success=None):
    """A finished run dir with eval.csv and a held-out evaluation; with `task`, a run of that task
    whose heldout.json records `phases` (a dict: name -> description), as parl.replay.heldout does.
    `last_success`: the last checkpoint's held-out success where it differs from the others'."""
    if task is not None:
        config = {**config, "env": {"task": {"name": task}}}
    d = root / f"{task or ''}{condition(config)}_s{config['seed']}".replace(" ", "_")
    d.mkdir(parents=True)
    (d / "config.yaml").write_text(yaml.safe_dump(config))
    (d / "train.csv").write_text("physics_step,decision_step,gradient_step,episode,return,success\n")
    (d / "summary.json").write_text(json.dumps({"finished": True}))
    rows = [{"physics_step": 100 * i, "success": int(k < round(s * 4)), "final_distance": 0.01}
            for i, s in enumerate(evals) for k in range(4)]
    pd.DataFrame(rows).to_csv(d / "eval.csv", index=False)
    ep = []
    for pick in PICKS:
        for k in range(4):
            rate = last_success if (pick == "last" and last_success is not None) else heldout_success
            r = {"pick": pick, "episode_seed": 7 + k, "success": int(k < round(rate * 4)), "completion_time": 6.0,
                 "touch_speed": 0.02, "touch_time": touch_time, "first_contact_peak_force": peak, "peak_force": peak,
                 "torque_variation": 0.001, "rms_acceleration": 0.1, "path_length": 0.05}
            r.update({f"{p}_{m}": 1.0 for p in phases for m in PHASE_METRICS})
            if touch_velocity is not None:   # (vertical, horizontal), m/s: phase columns version 2
                r.update(touch_vertical_speed=touch_velocity[0], touch_horizontal_speed=touch_velocity[1])
            ep.append(r)
    pd.DataFrame(ep).to_csv(d / "heldout.csv", index=False)
    rate = {p: heldout_success for p in PICKS} | ({"last": last_success} if last_success is not None else {})
    picks = {p: {"physics_step": 300, "success_rate": rate[p], "training_time_success": 1.0,
                 "success_by_time_limit": {"5.0": 0.0, "20.0": heldout_success}} for p in PICKS}
    protocol = {"seed_first": 7, "seed_stop": 11, **({"task": task, "phases": phases} if task else {})}
    (d / "heldout.json").write_text(json.dumps({"protocol": protocol, "picks": picks}))
    return d


def build_page(runs: Path) -> tuple[str, Path]:
    """The page of the runs under `runs` (built into runs/page) and its folder."""
    out = runs / "page"
    assert R.main([str(runs), "--out", str(out), "--reps", "100"]) == 0
    return (out / "README.md").read_text(), out


def test_page_from_run_dirs(tmp_path):
    for s in range(3):
        write_run(tmp_path, cfg("apf", s), 1.0, 10.0)
        write_run(tmp_path, cfg("vices", s), 0.5, 30.0)
        write_run(tmp_path, cfg("vices", s, bounds=["v_max", "l_max"]), 0.75, 12.0)
    text, out = build_page(tmp_path)
    assert (out / "heldout.png").is_file()
    runs = pd.read_csv(out / "runs.csv")
    assert len(runs) == 9 and set(runs["condition"]) == {"apf", "vices", "vices+bounded reference"}
    # the held-out success of each group: 12 of 12 episodes is not certain (the two-level interval
    # resamples each seed's episodes, with half an episode of prior on each outcome)
    low = re.search(r"\| PA-RL \| 3/3 \| 100\.0% \[(\d+\.\d)%, 100\.0%\] \|", text)
    assert low and 50.0 < float(low.group(1)) < 100.0, low
    assert re.search(r"\| VICES \| 3/3 \| 50\.0% \[\d+\.\d%, \d+\.\d%\] \|", text)
    # attribution: field under the same bound, and the bound's effect on VICES, each a measured
    # difference with its permutation p over 3 + 3 seeds (smallest possible: 2 of 20 relabelings)
    lines = text.splitlines()
    k = next(i for i, l in enumerate(lines) if "| PA-RL - VICES (bounded reference) | success (held-out, selected) | +25.0% |" in l)
    assert "| 0.1 | 3 / 3 | 0.1 | none (smallest p 0.1 ≥ 0.05) | **open** |" in lines[k]
    assert lines[k + 1].startswith("|  |  | peak force (N) | -2.00 | [-2.00, -2.00] | 0.1 |")
    assert "| D_tau (N m) | +0.0000 |" in lines[k + 2] and "| completion time (s, successes) | +0.00 |" in lines[k + 6]
    k = next(i for i, l in enumerate(lines) if "| VICES (bounded reference) - VICES | success (held-out, selected) | +25.0% |" in l)
    assert lines[k + 1].startswith("|  |  | peak force (N) | -18.00 |")
    claims = pd.read_csv(out / "claims.csv")
    row = claims[(claims["comparison"] == "PA-RL - VICES (bounded reference)") & (claims["figure"] == "peak_force")]
    assert len(row) == 1 and row["difference"].iloc[0] == pytest.approx(-2.0) and row["p"].iloc[0] == pytest.approx(0.1)
    assert "not run yet: PA-RL (workspace only)" in text
    assert "P(PA-RL > other)" in text and "| VICES | 1.00 [1.00, 1.00] | 3 / 3 |" in text
    # the landing check: peak / touch speed per episode (10 N at 20 mm/s: 500 N s/m) beside the analytic band
    assert "Landing check" in text and "PA-RL 500, VICES 1500, VICES (bounded reference) 600 N s/m" in text
    assert f"predicts {R.LANDING_BAND[0]:.0f}-{R.LANDING_BAND[1]:.0f} N s/m" in text
    assert (out / "landing.png").is_file() and "![landing](landing.png)" in text


def test_a_side_of_one_seed_is_named_beside_its_ci(tmp_path):
    # a condition whose first seed has landed: its CI can only carry the other side's spread
    for s in range(3):
        write_run(tmp_path, cfg("apf", s), [1.0, 0.75, 0.5][s], 10.0)
        write_run(tmp_path, cfg("vices", s), 0.5, 30.0)
    write_run(tmp_path, cfg("vices", 0, bounds=["v_max", "l_max"]), 0.75, 12.0)
    text, _ = build_page(tmp_path)
    line = next(l for l in text.splitlines() if "| PA-RL - VICES (bounded reference) |" in l)
    assert "1 seed of VICES (bounded reference): its spread is its episodes' only" in line
    assert "1 seed of" in next(l for l in text.splitlines() if "| VICES (bounded reference) - VICES |" in l)
    assert "1 seed of" not in next(l for l in text.splitlines() if "| PA-RL - PA-RL (workspace only) |" in l)
    assert "| VICES (bounded reference) |" in text and "| 3 / 1 |" in text
    assert "A condition of 1 seed so far: its CI spans PA-RL's seeds only." in text


def test_unfinished_runs_are_left_out(tmp_path):
    write_run(tmp_path, cfg("apf", 0), 1.0, 10.0)
    d = write_run(tmp_path, cfg("apf", 1), 0.0, 10.0)
    (d / "summary.json").write_text(json.dumps({"finished": False}))
    df = R.load_rows([tmp_path])
    assert list(df["seed"]) == [0]


def test_page_refuses_runs_without_heldout(tmp_path):
    d = write_run(tmp_path, cfg("apf", 0), 1.0, 10.0)
    (d / "heldout.json").unlink()
    assert R.main([str(tmp_path), "--out", str(tmp_path / "p")]) == 2


def test_a_touch_on_the_first_tick_is_flagged_as_no_contact(tmp_path):
    # a held-out evaluation older than the contact channel: its F/T touch passes 1 N on the first tick
    for sd in range(2):
        write_run(tmp_path, cfg("apf", sd), 1.0, 10.0)
        write_run(tmp_path, cfg("apf", sd, bounds=[]), 0.9, 100.0, touch_time=0.0)
    text, out = build_page(tmp_path)
    assert "**PA-RL (workspace only): the touch falls on the first tick in 8 of 8 episodes**" in text
    assert "**PA-RL: the touch" not in text


def test_the_paper_claims_are_answered_with_held_out_figures(tmp_path):
    for sd in range(2):
        write_run(tmp_path, cfg("apf", sd), 1.0, 10.0)
    text, out = build_page(tmp_path)
    assert "| PA-RL reaches 100 % success | PA-RL - 100 % | success | +0.0% | [" in text
    assert "2 of 2 PA-RL seeds reach 100 % on their 4 held-out episodes" in text
    assert "| PA-RL - the paper's 9.1 N | peak force (N) | +0.90 | [+0.90, +0.90] | 0.5 | 2 | 0.5 |" in text
    assert "| 9.1 ± 0.45 N |" in text and "| 0.0599 ± 0.0016 m/s² |" in text
    assert "No baseline has a held-out evaluation yet." in text
    for sd in range(2):
        write_run(tmp_path, cfg("vices", sd), 0.5, 30.0)
        write_run(tmp_path, cfg("tcp_pose", sd), 0.25, 30.0)
    text, out = build_page(tmp_path)
    assert "| VICES (the best here) - 92.6% | success | -42.6% |" in text
    # the same motion on both sides: a relative difference of 0, beside the paper's reduction
    assert "| D_tau (N m) | +0.0000 | [+0.0000, +0.0000] | 1 | 2 / 2 |" in text
    assert "| < 0: -55.4% against the best baseline (here +0.0%) |" in text
    assert re.search(r"\| PA-RL beats TCP-Pose( \(lr 0\.0003\))? \| PA-RL - TCP-Pose", text)


def test_the_phase_columns_are_the_tasks(tmp_path):
    """A task's page names its own phases (the descriptions heldout.json records), leaves out the
    paper's claims and the landing band of the paper's block, and a page of one task refuses
    runs of another."""
    phases = {"approach": "until the first contact", "following": "from the first contact on"}
    for sd in range(2):
        write_run(tmp_path / "sf", cfg("vices", sd), 0.5, 12.0, task="surface_following", phases=phases)
    text, out = build_page(tmp_path / "sf")
    assert text.startswith("# Held-out comparison: surface_following")
    assert "approach: until the first contact; following: from the first contact on." in text
    head = next(line for line in text.splitlines() if line.startswith("| condition | touch speed"))
    assert "| approach (s) | following (s) | peak force, following (N) | peak force, episode (N) |" in head
    assert "insertion" not in head and "contact (s)" not in head
    assert "The paper's claims" not in text and "predicts" not in text
    assert "VICES 600 N s/m." in text
    # peg-in-hole runs whose heldout.json predates the recorded phases: read off heldout.csv
    for sd in range(2):
        write_run(tmp_path / "peg", cfg("apf", sd), 1.0, 10.0)
    text, _ = build_page(tmp_path / "peg")
    assert "Phases (the task's, parl.evaluation.phases): approach; contact; insertion." in text
    assert "| contact (s) | insertion (s) | peak force, contact (N) | peak force, insertion (N) |" in text
    assert "The paper's claims" in text
    with pytest.raises(R.ReportError, match=r"the runs are of 2 tasks \(peg_in_hole: .*; surface_following: "):
        R.load_rows([tmp_path / "sf", tmp_path / "peg"])
    assert R.main([str(tmp_path / "sf"), "--reference", str(tmp_path / "peg"), "--out", str(out)]) == 2


def test_the_landing_check_reads_normal_plus_mu_sliding_speed(tmp_path):
    """With the touch velocity's parts, a landing's peak is read per v_n + mu v_t (the sliding
    landing of parl.replay.validation), its figure's axis too; the friction is the scene's."""
    import re

    from parl.tasks.peg_in_hole.scene import contact_classes

    assert {float(f.split()[0]) for f in re.findall(r'friction="([^"]+)"', contact_classes())} == {R.PEG_BLOCK_FRICTION}
    for sd in range(2):   # 10 N at 10 mm/s down, sliding at 20 mm/s: 10 / (0.010 + 0.3 x 0.020) = 625 N s/m
        write_run(tmp_path, cfg("vices", sd), 1.0, 10.0, touch_velocity=(0.010, 0.020))
    text, out = build_page(tmp_path)
    assert "per unit v_n + mu v_t (the touch velocity's vertical and horizontal parts, mu = 0.3), per episode, " \
           "is VICES 625 N s/m" in text
    assert "| touch, vertical (mm/s) | touch, horizontal (mm/s) |" in text and "| 20 | 10 | 20 | 10 |" in text
    assert "record the touch speed's magnitude only" not in text and (out / "landing.png").is_file()


def test_the_sustain_claim_and_the_both_terminal_row(tmp_path):
    # VICES with terminal success keeps its selected checkpoints' success (0.75) at the last only on
    # seed 0 (0.75 -> 0.75, 0.25, 0.0: a paired drop of 0 / 0.5 / 0.75, mean 0.4167)
    for s in range(3):
        write_run(tmp_path, cfg("apf", s, success_value="terminal"), 1.0, 10.0)
        write_run(tmp_path, cfg("vices", s, success_value="terminal"), 0.75, 30.0, last_success=[0.75, 0.25, 0.0][s])
        write_run(tmp_path, cfg("apf", s), 1.0, 10.0, last_success=0.75)
    text, _ = build_page(tmp_path)
    assert "| PA-RL: selected - last checkpoint | success (paired per episode) | +25.0% |" in text
    assert "| PA-RL (terminal success): selected - last checkpoint | success (paired per episode) | +0.0% |" in text
    assert "| VICES (terminal success): selected - last checkpoint | success (paired per episode) | +41.7% |" in text
    lines = text.splitlines()
    k = next(i for i, l in enumerate(lines) if "both with terminal success" in l)
    assert "| PA-RL (terminal success) - VICES (terminal success) | success (held-out, selected) | +25.0% |" in lines[k]
    assert lines[k + 1].startswith("|  |  | peak force (N) | -20.00 |")


@pytest.mark.long
def test_the_committed_confirmatory_page_rebuilds_from_its_committed_runs(tmp_path):
    """docs/results/confirmatory is what `python -m parl.report.heldout` makes of the committed run
    records (scripts/confirmatory_report.sh's last step): the page and claims.csv, byte for byte."""
    root = Path(__file__).resolve().parents[1] / "docs" / "results"
    page = root / "confirmatory"
    cpu = re.search(r"^Runs trained on: (.*)\.$", (page / "README.md").read_text(), re.M).group(1)
    assert R.main([str(page / "runs"), "--reference", str(root / "equal_time" / "runs"), "--out", str(tmp_path),
                   "--cpu", cpu]) == 0
    for name in ("README.md", "claims.csv", "runs.csv"):
        assert (tmp_path / name).read_bytes() == (page / name).read_bytes(), name


def test_d_tau_is_split_at_each_conditions_decision_boundaries(tmp_path):
    for s in range(2):
        write_run(tmp_path, cfg("apf", s), 1.0, 10.0)
        d = write_run(tmp_path, cfg("vices", s, bounds=["v_max", "l_max"]), 1.0, 12.0)
        h = pd.read_csv(d / "heldout.csv")
        h.assign(tau_var_boundary=0.02, tau_var_between=0.002, tau_var_boundary_share=0.7).to_csv(d / "heldout.csv", index=False)
    text, out = build_page(tmp_path)
    section = text.split("## D_tau at the decision boundaries")[1].split("##")[0]
    assert "| PA-RL | not evaluated (rerun `python -m parl.replay.heldout`) |" in section
    assert "| VICES (bounded reference) | 0.0010 [0.0010, 0.0010] | 0.0200 [0.0200, 0.0200] | 0.0020 [0.0020, 0.0020] | 70% [70%, 70%] |" in section
    assert "| D_tau between decision boundaries (N m) | n/a |" in text    # PA-RL's side lacks it


def test_the_paper_figures_under_each_reading(tmp_path):
    """Each reading's seed mean per condition, the reading closest to the paper's PA-RL value, and
    whether the order of the conditions changes with the reading; a condition not refreshed yet is
    named as missing, not averaged."""
    from parl.report.heldout import READINGS
    for s in range(2):
        for action, peak, scale in (("apf", 10.0, 1.0), ("vices", 20.0, 2.0)):
            d = write_run(tmp_path, cfg(action, s), 1.0, peak)
            h = pd.read_csv(d / "heldout.csv")
            # peak force: PA-RL 10 raw, 9.2 at 10 Hz (closest to the paper's 9.10); VICES twice each.
            # A_RMS at the decisions: VICES below PA-RL (the order changes for that reading only).
            vals = {"peak_force_filtered": 9.6, "peak_force_10hz": 9.2, "peak_force_after_1s": 9.9,
                    "peak_force_filtered_after_1s": 9.5, "peak_force_10hz_after_1s": 9.3,
                    "rms_acceleration_100hz": 0.08, "rms_acceleration_decision": 0.05 if action == "apf" else 0.01,
                    "rms_acceleration_after_1s": 0.09, "rms_acceleration_100hz_after_1s": 0.07,
                    "rms_acceleration_decision_after_1s": 0.05 if action == "apf" else 0.01}
            h.assign(**{k: (v * scale if k.startswith("peak") or "decision" not in k else v) for k, v in vals.items()},
                     rms_acceleration=0.1 * scale).to_csv(d / "heldout.csv", index=False)
    write_run(tmp_path, cfg("vices", 0, bounds=["v_max", "l_max"]), 1.0, 12.0)   # no readings columns
    text, _ = build_page(tmp_path)
    section = text.split("## The paper's motion figures under each reading")[1].split("\n## ")[0]
    assert len(READINGS["peak_force"]) == len(READINGS["rms_acceleration"]) == 6
    assert "| raw | 10.00 | 20.00 | PA-RL < VICES |" in section
    assert "| 10 Hz low-pass | 9.20 | 18.40 | PA-RL < VICES |" in section
    assert "Closest here: 10 Hz low-pass (9.20 N, +1% from it)." in section
    assert "The order of the conditions is the same under every reading." in section
    assert "| at the decisions | 0.0500 | 0.0100 | VICES < PA-RL |" in section
    assert "The order of the conditions changes with the reading (2 different orders)." in section
    assert "Not evaluated under the readings yet: VICES (bounded reference)." in section


def test_the_off_grid_set_beside_the_grid_set(tmp_path):
    """A condition's selected checkpoints on the grid and off it, with off - grid; a condition
    without the off-grid file is named, not shown as zero."""
    for s in range(3):
        d = write_run(tmp_path, cfg("apf", s), 1.0, 10.0)
        h = pd.read_csv(d / "heldout.csv")
        h.assign(success=(h["episode_seed"] % 2 == 0).astype(int)).to_csv(d / "heldout_offgrid.csv", index=False)
        write_run(tmp_path, cfg("vices", s), 0.5, 30.0)
    text, _ = build_page(tmp_path)
    section = text.split("## Positions the selection never saw")[1].split("\n## ")[0]
    row = next(l for l in section.splitlines() if l.startswith("| PA-RL |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[1] == "3" and cells[2].startswith("100.0%") and cells[3].startswith("50.0%") and cells[4] == "-50.0%"
    assert "No off-grid set yet: VICES." in section


def test_a_condition_with_part_of_its_seeds_off_the_grid_is_not_shown(tmp_path):
    for s in range(2):
        d = write_run(tmp_path, cfg("apf", s), 1.0, 10.0)
        if s == 0:
            pd.read_csv(d / "heldout.csv").to_csv(d / "heldout_offgrid.csv", index=False)
    text, _ = build_page(tmp_path)
    section = text.split("## Positions the selection never saw")[1].split("\n## ")[0]
    assert "_No condition has the off-grid set of every seed yet" in section
    assert "No off-grid set yet: PA-RL (1 of 2 seeds so far)." in section


@pytest.mark.parametrize("task, timeout, sentence, heads", [
    ("peg_in_hole", 20.0, "The 20 s timeout is this project's reading", ["5s", "7.5s", "10s", "12.5s", "15s", "17.5s", "20s"]),
    ("surface_following", 12.0, "The task times out at 12 s", ["5s", "7.5s", "10s", "12s"]),
])
def test_the_time_limits_stop_at_the_runs_own_timeout(tmp_path, task, timeout, sentence, heads):
    """Limits past the runs' timeout (their configs' env.task.timeout) read the same as the
    timeout: surface following's (12 s) page ends at it, its last column the held-out success of
    whole episodes."""
    limits = (5, 7.5, 10, 12.5, 15, 17.5, 20)
    run = tmp_path / "run"
    run.mkdir()
    (run / "config.yaml").write_text(yaml.safe_dump({"env": {"task": {"name": task, "timeout": timeout}}}))
    (run / "summary.json").write_text(json.dumps({"finished": True}))
    (run / "train.csv").write_text("physics_step\n")
    assert R.runs_timeout([run]) == timeout
    df = pd.DataFrame([{"task": task, "condition": "apf", "heldout": True, "heldout_selected": 0.5,
                        **{f"success_within_{t:g}s": min(0.5, t / 40) for t in limits}}])
    assert R.timeout_sentence(df, timeout).startswith(sentence)
    table = R.time_limit_section(df, timeout).splitlines()
    assert table[0] == "| condition | " + " | ".join(heads) + " |"
    assert table[2].endswith("| 50.0% |")


def test_claims_records_keep_one_column_order_whether_or_not_the_difference_was_run():
    """claims.csv takes its columns from its first record: a comparison not run yet (no Evidence) has
    the same keys in the same order as one that was, so a page whose first row is not run reads the same."""
    from parl.report.statistics import Evidence
    run = R.evidence_record("claims", "w", "A - B", "success", Evidence(0.1, 0.0, 0.2, 0.04, 0.01, 0.05, (3, 3)), "> 0")
    not_run = R.evidence_record("claims", "w", "A - B", "", None, "> 0")
    assert list(run) == list(not_run)
    assert list(run)[-1] == "paper" and run["seeds"] == "3 / 3" and not_run["difference"] is None
    frame = pd.DataFrame([not_run, run])
    assert list(frame.columns) == list(run)
