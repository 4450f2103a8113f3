"""Run every notebook in notebooks/ as a fresh clone would (outputs/ empty, so each reads the
committed results it falls back to) and write it back with its outputs, so the figures and tables
show where the notebook is read without a kernel (GitHub, nbviewer, an editor). Each notebook's
metadata records the sha256 of its code cells; tests/test_notebooks.py fails when a cell changed
without a rerun of this script.

    python scripts/execute_notebooks.py            # all four, ~2-4 min on 2 cores
    python scripts/execute_notebooks.py notebooks/heldout.ipynb
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))


def code_hash(nb) -> str:
    """sha256 over the notebook's code cells' sources, in order (what the outputs were made from)."""
    h = hashlib.sha256()
    for c in nb.cells:
        if c.cell_type == "code":
            h.update("".join(c.source).encode())
            h.update(b"\0")
    return h.hexdigest()


def kernel_spec(d: Path) -> Path:
    """A 'python3' kernelspec running this interpreter (the venv's), found first through JUPYTER_PATH."""
    spec = d / "kernels" / "python3"
    spec.mkdir(parents=True, exist_ok=True)
    (spec / "kernel.json").write_text(json.dumps({
        "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
        "display_name": "Python 3", "language": "python"}))
    return d


def execute_as_fresh_clone(path: Path, work: Path, timeout: int = 600):
    """The notebook executed in a copy of the repository's layout whose outputs/ holds no run
    (docs/ linked to this checkout's): it reads the committed results, as in a fresh clone."""
    import nbclient
    import nbformat
    clone = work / "clone"
    (clone / "notebooks").mkdir(parents=True, exist_ok=True)
    (clone / "outputs").mkdir(exist_ok=True)
    if not (clone / "docs").exists():
        (clone / "docs").symlink_to(ROOT / "docs")
    env = {"PYTHONPATH": str(ROOT), "JUPYTER_PATH": str(kernel_spec(work / "jupyter")),
           "PYDEVD_DISABLE_FILE_VALIDATION": "1", "OMP_NUM_THREADS": "1", "MPLBACKEND": "module://matplotlib_inline.backend_inline"}
    saved = {k: os.environ.get(k) for k in (*env, "PARL_REPORT_RUNS")}
    os.environ.update(env)
    os.environ.pop("PARL_REPORT_RUNS", None)
    try:
        nb = nbformat.read(path, as_version=4)
        nbclient.NotebookClient(nb, kernel_name="python3", timeout=timeout, startup_timeout=120,
                                resources={"metadata": {"path": str(clone / "notebooks")}}).execute()
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    return nb


def relative_paths(output) -> None:
    """Paths in an output's text relative to the repository (a table's run dirs resolve through
    the clone's docs/ link to this checkout): no machine's own paths in a committed notebook."""
    def rel(text):
        return text.replace(f"{ROOT}/", "") if isinstance(text, str) else [rel(t) for t in text]
    if "text" in output:
        output["text"] = rel(output["text"])
    for kind in ("text/plain", "text/markdown", "text/html"):
        if kind in output.get("data", {}):
            output["data"][kind] = rel(output["data"][kind])


def main(argv=None) -> int:
    import nbformat
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("paths", nargs="*", type=Path, default=NOTEBOOKS)
    a = ap.parse_args(argv)
    for path in a.paths:
        with tempfile.TemporaryDirectory(prefix="parl_nb_") as d:
            nb = execute_as_fresh_clone(path.resolve(), Path(d))
        for c in nb.cells:   # the kernel's timings differ run to run: not part of the record
            c.metadata.pop("execution", None)
            for o in c.get("outputs", []):
                relative_paths(o)
        nb.metadata["parl"] = {"code_sha256": code_hash(nb),
                               "executed_on": "the committed results (outputs/ empty), by scripts/execute_notebooks.py"}
        nbformat.write(nb, path)
        print(f"{path}: executed, {sum(len(c.get('outputs', [])) for c in nb.cells if c.cell_type == 'code')} outputs",
              file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
