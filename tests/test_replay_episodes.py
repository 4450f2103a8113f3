"""parl.replay.buffer (a checkpoint's replay ring in time order, split into episodes) and
`python -m parl.replay.episodes` (how the replayed training episodes ended)."""
from __future__ import annotations

import os
import re
import subprocess
import sys

import numpy as np
import pytest
import torch

from conftest import REPO, smoke_run
from parl.replay.buffer import ReplayColumns, episode_spans
from parl.replay.episodes import episode_table


def ring_checkpoint(rows: list[float], cursor: int, filled: int) -> dict:
    """A checkpoint dict whose replay storage holds `rows` (one value per row) as "next.reward"."""
    t = torch.tensor(rows, dtype=torch.float32).reshape(-1, 1)
    return {"replay_buffer": {"_storage": {"_storage": {"next.reward": t}, "_len": filled},
                              "_writer": {"_cursor": cursor}}}


def test_replay_columns_read_a_wrapped_ring_oldest_first():
    # 5 rows, written 0..6: rows 0-1 were overwritten by writes 5-6, the cursor is at 2 (oldest)
    col = ReplayColumns(ring_checkpoint([5, 6, 2, 3, 4], cursor=7, filled=5))
    assert col.flag("next.reward").tolist() == [2, 3, 4, 5, 6]
    # not yet full: the filled rows in order, the unfilled tail ignored
    col = ReplayColumns(ring_checkpoint([0, 1, 2, 99, 99], cursor=3, filled=3))
    assert col.flag("next.reward").tolist() == [0, 1, 2] and "next.reward" in col and "action" not in col


def test_replay_columns_refuse_a_checkpoint_without_a_buffer():
    with pytest.raises(ValueError, match="no replay buffer"):
        ReplayColumns({"learner": {}})


def test_episode_spans_end_at_each_done_and_drop_the_running_one():
    done = np.array([0, 0, 1, 0, 1, 1, 0, 0], dtype=bool)
    assert episode_spans(done) == [(0, 2), (3, 4), (5, 5)]
    assert episode_spans(np.zeros(4, dtype=bool)) == []


def test_episode_table_counts_terminations_lengths_returns_and_forces():
    # four episodes: terminated after 2, truncated after 3, terminated after 1, truncated after 2
    done = np.array([0, 1, 0, 0, 1, 1, 0, 1], dtype=bool)
    term = np.array([0, 1, 0, 0, 0, 1, 0, 0], dtype=bool)
    reward = np.arange(8, dtype=float)
    force = np.array([1, 40, 2, 3, 4, 31, 5, 6], dtype=float)
    rows = episode_table(reward, episode_spans(done), term, force, blocks=2)
    assert [r["episodes"] for r in rows] == ["0-1", "2-3"]
    assert rows[0]["terminated"] == 0.5 and rows[1]["terminated"] == 0.5
    assert rows[0]["length"] == 2.5 and rows[0]["length_range"] == (2, 3)
    assert rows[0]["return"] == pytest.approx(((0 + 1) + (2 + 3 + 4)) / 2)
    assert rows[0]["peak_force"] == pytest.approx((40 + 4) / 2) and rows[1]["peak_force"] == pytest.approx((31 + 6) / 2)
    assert episode_table(reward, episode_spans(done), term, None, blocks=9)[0]["peak_force"] is None   # more blocks than episodes
    assert episode_table(reward, episode_spans(np.zeros(8, dtype=bool)), term, force, blocks=2) == []


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "parl.replay.episodes", *map(str, args)], capture_output=True,
                          text=True, cwd=REPO, env={**os.environ, "OMP_NUM_THREADS": "1"}, timeout=300)


def test_the_command_tables_a_real_runs_replay(tmp_path_factory, capsys):
    from parl.replay.episodes import main
    run = smoke_run("tcp_vel", tmp_path_factory.getbasetemp())   # test_critic's smoke run, trained once per worker
    assert main([str(run), "--blocks", "2", "--show", "1", "--tail", "3"]) == 0
    out = capsys.readouterr().out
    assert "replayed transitions" in out and "| episodes (oldest first) |" in out
    ended, terminated = map(int, re.search(r"([\d,]+) ended episodes, (\d+) of them terminated", out).groups())
    assert 1 <= ended and terminated <= ended
    blocks = [line for line in out.splitlines() if re.match(r"\| \d+-\d+ \|", line)]
    assert 1 <= len(blocks) <= 2
    assert out.count("terminated episode of") == min(terminated, 1)


def test_the_command_names_bad_input(tmp_path):
    p = _cli(tmp_path, "--blocks", "0")
    assert p.returncode == 2 and "--blocks=0: allowed: >= 1" in p.stderr
    p = _cli(tmp_path)
    assert p.returncode == 2 and "no checkpoint.pt" in p.stderr
