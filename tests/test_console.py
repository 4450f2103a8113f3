"""What a run writes to a log that is not a terminal: no ANSI codes, no TorchRL INFO line, a
throttled progress bar, the run plan, and no empty main.log in the run dir."""
from __future__ import annotations

import io
import logging
import os
import re
import subprocess
import sys
from pathlib import Path

from parl.training.console import NON_TTY_REFRESH_S, progress_bar_options, quiet_torchrl

ROOT = Path(__file__).resolve().parents[1]


def test_progress_bar_off_a_terminal_is_throttled_and_plain():
    opts = progress_bar_options(io.StringIO())
    assert opts["mininterval"] == NON_TTY_REFRESH_S >= 30 and opts["ascii"] is True


def test_torchrl_logger_is_quiet_and_plain_off_a_terminal(monkeypatch):
    import torchrl  # noqa: F401  (installs its coloured handler)
    log = logging.getLogger("torchrl")
    monkeypatch.delenv("RL_LOGGING_LEVEL", raising=False)
    old = [(h, h.formatter, getattr(h, "stream", None)) for h in log.handlers]
    level = log.level
    buf = io.StringIO()
    try:
        for h in log.handlers:
            if isinstance(h, logging.StreamHandler):
                h.setStream(buf)
        quiet_torchrl()
        assert not log.isEnabledFor(logging.INFO)
        log.warning("a warning")
        assert "a warning" in buf.getvalue() and "\x1b[" not in buf.getvalue()
    finally:
        log.setLevel(level)
        for h, f, s in old:
            h.setFormatter(f)
            if s is not None:
                h.setStream(s)


def test_a_run_logged_to_a_file_has_no_ansi_no_storage_line_and_no_empty_main_log(tmp_path):
    run = tmp_path / "run"
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1"}
    env.pop("RL_LOGGING_LEVEL", None)
    p = subprocess.run([sys.executable, "-m", "parl.main", "experiment=smoke", "action=tcp_vel", "progress=true",
                        f"hydra.run.dir={run}"], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]
    out = p.stdout + p.stderr
    assert "\x1b[" not in out and "LazyTensorStorage" not in out, out[-2000:]
    assert "parl: run plan" in p.stderr and "250 decisions of 16 physics steps" in p.stderr, p.stderr[-2000:]
    assert out.count("\r") <= 3, out.count("\r")   # the bar's first and last states, not every update
    assert not (run / "main.log").exists()
    assert (run / "eval.csv").is_file()
    # the bar's last state and the final line show the same last evaluation, formatted alike
    done = re.search(r"last eval success (\d+\.\d %)", p.stdout)
    bar = re.findall(r"eval_succ=(\d+\.\d)%", out)
    assert done and bar and f"{bar[-1]} %" == done.group(1), (done, bar[-3:])
