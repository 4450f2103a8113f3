"""Every notebook in notebooks/ runs top to bottom (nbclient, a real ipykernel) on a real sweep of
smoke trainings (the session fixture `real_sweep` of conftest.py), with no cell error, and shows
its figures inline."""
from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((REPO / "notebooks").glob("*.ipynb"))
EXPECTED = {"learning_efficiency.ipynb", "task_performance.ipynb", "motion_quality.ipynb", "heldout.ipynb"}

nbformat = pytest.importorskip("nbformat", reason="pip install -e '.[test]' (nbformat, nbclient, ipykernel)")
_spec = importlib.util.spec_from_file_location("execute_notebooks", REPO / "scripts" / "execute_notebooks.py")
execute_notebooks = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(execute_notebooks)
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")


@pytest.fixture(scope="module")
def kernel_dir(tmp_path_factory):
    """A 'python3' kernelspec running this interpreter (the venv's), found first through
    JUPYTER_PATH: works from a fresh clone without `ipykernel install`, and never picks up a
    system-wide python3 kernel of another interpreter."""
    d = tmp_path_factory.mktemp("jupyter")
    spec = d / "kernels" / "python3"
    spec.mkdir(parents=True)
    (spec / "kernel.json").write_text(json.dumps({
        "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
        "display_name": "Python 3 (parl test)", "language": "python"}))
    return d


def test_the_notebooks_exist_and_use_parl_report():
    assert {p.name for p in NOTEBOOKS} == EXPECTED
    for p in NOTEBOOKS:
        nb = nbformat.read(p, as_version=4)
        first = "".join(nb.cells[0].source)
        assert nb.cells[0].cell_type == "code" and "RUNS = " in first and "PARL_REPORT_RUNS" in first, p.name
        code = "\n".join("".join(c.source) for c in nb.cells if c.cell_type == "code")
        assert "parl.report" in code and "parl.training" not in code and "parl.main" not in code, p.name
        assert "import matplotlib.pyplot" not in code and ".subplots(" not in code, p.name  # no copied plotting


# figures each notebook shows on the committed results (at least)
COMMITTED_FIGURES = {"learning_efficiency": 2, "task_performance": 2, "motion_quality": 1, "heldout": 2}


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_the_committed_notebooks_carry_outputs_of_their_current_cells(path):
    """Read without a kernel (GitHub, nbviewer), a notebook shows its figures: committed executed
    on the committed results (scripts/execute_notebooks.py), every code cell run, no error, no
    machine's paths, and made from the cells as they are now (the code hash in its metadata)."""
    nb = nbformat.read(path, as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert nb.metadata.get("parl", {}).get("code_sha256") == execute_notebooks.code_hash(nb), (
        f"{path.name}: its cells changed since it was executed; run `python scripts/execute_notebooks.py {path}`")
    assert all(c.execution_count is not None for c in code), path.name
    outs = [o for c in code for o in c.outputs]
    assert not [o for o in outs if o.output_type == "error"], path.name
    assert sum("image/png" in o.get("data", {}) for o in outs) >= COMMITTED_FIGURES[path.stem], path.name
    text = path.read_text()
    assert "/tmp/" not in text and str(REPO) not in text, path.name


@pytest.mark.slow
@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_executes_on_real_sweep(path, real_sweep, kernel_dir, monkeypatch):
    monkeypatch.setenv("PARL_REPORT_RUNS", str(real_sweep))
    monkeypatch.setenv("JUPYTER_PATH", str(kernel_dir))
    monkeypatch.setenv("PYDEVD_DISABLE_FILE_VALIDATION", "1")
    nb = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(nb, kernel_name="python3", timeout=120, startup_timeout=120,
                                     resources={"metadata": {"path": str(path.parent)}})
    client.execute()     # raises CellExecutionError on any cell error
    outs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    assert not [o for o in outs if o.output_type == "error"]
    text = "".join(o.get("text", "") for o in outs if o.output_type == "stream")
    if path.stem == "heldout":   # smoke runs have no held-out evaluation: it says so and shows nothing
        assert "TCP-Vel" in text and "seeds [1, 2]" in text and "no run has a held-out evaluation" in text, text
        return
    assert "TCP-Vel" in text and "seeds [1, 2]" in text, text    # it read the sweep, not outputs/
    pngs = [o for o in outs if o.output_type in ("display_data", "execute_result") and "image/png" in o.data]
    n_fig = {"learning_efficiency": 2, "task_performance": 2, "motion_quality": 1}[path.stem]
    assert len(pngs) >= n_fig, path.name


@pytest.mark.long
@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_executes_on_committed_results_when_outputs_is_empty(path, tmp_path, monkeypatch):
    """A fresh clone: outputs/ holds no run, no PARL_REPORT_RUNS; the notebook reads the committed
    equal-time comparison (docs/results/equal_time/runs) and every cell runs. (Long: ~45 s for the
    four on the committed runs, which grow with every finished run; make test runs each notebook
    on a real sweep, and the committed outputs are checked against the current cells.)"""
    monkeypatch.delenv("PARL_REPORT_RUNS", raising=False)
    nb = execute_notebooks.execute_as_fresh_clone(path, tmp_path)
    outs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    assert not [o for o in outs if o.output_type == "error"]
    text = "".join(o.get("text", "") for o in outs if o.output_type == "stream")
    if path.stem == "heldout":   # the committed confirmatory comparison, with its held-out evaluations
        assert "docs/results/confirmatory/runs" in text and "seeds [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]  held out: 10" in text, text
        pngs = [o for o in outs if "image/png" in o.get("data", {})]
        assert len(pngs) >= 2   # success and landing
        return
    assert "docs/results/equal_time/runs" in text, text
    for label in ("PA-RL", "TCP-Vel", "TCP-Pose", "VICES"):
        assert f"{label}".ljust(9) + " seeds [0, 1, 2]" in text, (label, text)
    if path.stem == "task_performance":
        # the committed runs have no trajectories; a committed confirmatory run does: every cell has data
        assert "the committed PA-RL seed" in text, text
        trajectory_cell = nb.cells[10]
        assert any("image/png" in o.get("data", {}) for o in trajectory_cell.outputs)
