"""Smoke tests for the APF field plot and its CLI (in-process, to stay fast)."""

from __future__ import annotations

import numpy as np
import pytest

from parl.control.apf import APFDecoder
from parl.viz.__main__ import main
from parl.viz.field import plot_apf_field

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _assert_png(path):
    data = path.read_bytes()
    assert len(data) > 10_000  # a real two-panel figure, not an empty canvas
    assert data[:8] == PNG_MAGIC


def test_cli_default_writes_png(tmp_path, capsys):
    out = tmp_path / "sub" / "fig.png"
    assert main(["field", "--out", str(out), "--grid", "9"]) == 0
    _assert_png(out)
    assert capsys.readouterr().out.strip() == str(out)


def test_cli_with_action_writes_png(tmp_path, capsys):
    out = tmp_path / "fig.png"
    action = [str(v) for v in np.linspace(-1, 1, 14)]
    assert main(["field", "--out", str(out), "--grid", "9", "--action", *action]) == 0
    _assert_png(out)


def test_cli_rejects_bad_action_length(tmp_path, capsys):
    out = tmp_path / "fig.png"
    assert main(["field", "--out", str(out), "--action", "0", "0", "0"]) == 2
    assert "5N+4" in capsys.readouterr().err
    assert not out.exists()


def test_plot_other_gaussian_counts(tmp_path):
    # N = 0 (linear only) must plot without Gaussian artists; arbitrary z slice.
    params = APFDecoder(num_gaussians=0).decode(np.zeros(4))
    out = plot_apf_field(params, goal_hat=[0.3, 0.0, 0.1], out_png=tmp_path / "n0.png", z_slice=0.02, grid=7)
    _assert_png(out)
    with pytest.raises(ValueError, match="envelope"):
        plot_apf_field(params, out_png=tmp_path / "bad.png", envelope_low=(0, 0, 0), envelope_high=(0, 1, 1))
