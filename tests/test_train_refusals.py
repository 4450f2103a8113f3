"""`parl-train` and `python -m parl.main` are one entry (parl.main:main): every refusal of issue
#47's list is one line on stderr, exit 2, no traceback and nothing written (no run dir, no
.hydra/, no logger dir), checked before Hydra creates any dir -- through the function the console
script calls (in this process, so the imports are paid once) and, for a sample, through the
console script itself as pip writes it (tests/test_entry_points.py)."""
from __future__ import annotations

import importlib.util
import pickle
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from test_entry_points import _console_script, _run

ROOT = Path(__file__).resolve().parents[1]

# (command line, what the one line must name): the fault and fuzz suite's config cases, which it
# also runs through the installed console script and `python -m parl.main`
_spec = importlib.util.spec_from_file_location("reliability_suite", ROOT / "scripts" / "reliability_suite.py")
_suite = sys.modules.setdefault("reliability_suite", importlib.util.module_from_spec(_spec))
if not hasattr(_suite, "CONFIG"):
    _spec.loader.exec_module(_suite)
REFUSED = _suite.CONFIG


def _argv(tmp: Path, args: list[str]) -> list[str]:
    return [*args, f"hydra.run.dir={tmp / 'run'}", f"hydra.sweep.dir={tmp / 'sweep'}"]


def test_the_console_script_is_the_checked_entry():
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts["parl-train"] == "parl.main:main"
    src = (ROOT / "parl" / "main.py").read_text()
    assert src.rstrip().endswith('if __name__ == "__main__":\n    main()')


@pytest.mark.parametrize("args,named", REFUSED, ids=[" ".join(a) for a, _ in REFUSED])
def test_refused_in_one_line_with_nothing_written(tmp_path, monkeypatch, capsys, args, named):
    from parl.main import main
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "argv", ["parl-train", *_argv(tmp_path, args)])
    with pytest.raises(SystemExit) as e:
        main()
    err = capsys.readouterr().err.strip().splitlines()
    assert e.value.code == 2 and len(err) == 1 and named in err[0], err
    assert err[0].startswith("parl: ")
    assert list(tmp_path.iterdir()) == [], sorted(p.name for p in tmp_path.rglob("*"))


def test_a_planted_rerun_pickle_is_never_loaded_by_the_console_script(tmp_path):
    planted = tmp_path / "planted"
    (planted / ".hydra").mkdir(parents=True)
    flag = tmp_path / "payload_ran"

    class Payload:
        def __reduce__(self):
            return (Path.touch, (flag,))

    (planted / ".hydra" / "config.pickle").write_bytes(pickle.dumps(Payload()))
    exe = _console_script(tmp_path, "parl-train")
    p, _ = _run([str(exe), "--experimental-rerun", str(planted / ".hydra" / "config.pickle")])
    assert p.returncode == 2 and "Traceback" not in p.stderr, p.stderr[-2000:]
    assert not flag.exists()
    # control: the file does run code when unpickled, so the refusal is what kept it from running
    subprocess.run([sys.executable, "-c", f"import pickle; pickle.load(open({str(planted / '.hydra' / 'config.pickle')!r}, 'rb'))"],
                   check=True, timeout=60)
    assert flag.exists()


def test_a_bad_later_job_is_refused_by_the_console_script_before_any_job_runs(tmp_path):
    exe = _console_script(tmp_path, "parl-train")
    out = tmp_path / "out"
    p, _ = _run([str(exe), *_argv(out, ["-m", "experiment=smoke", "seed=0,1.5"])])
    assert p.returncode == 2 and "Traceback" not in p.stderr, p.stderr[-2000:]
    assert p.stderr.strip().splitlines() == ["parl: invalid config: seed=1.5: expected int (Value '1.5' of type "
                                             "'float' could not be converted to Integer) (job experiment=smoke,seed=1.5)"]
    assert not out.exists()
