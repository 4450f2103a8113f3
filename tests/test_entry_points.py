"""Entry points: every console script of pyproject.toml and every module or script (scripts/, and
the study scripts kept beside their results under docs/results/) with a `__main__` answers --help with its usage and exit status 0 without starting any work, and
parl-train's Hydra tab completion works.

The console scripts are written here as pip writes them (shebang to this interpreter, import the
entry point, sys.exit(fn())), so the test needs no install; the modules run in this process
(runpy, as `python -m` runs them) with stdout captured, so the imports are paid once."""
from __future__ import annotations

import contextlib
import io
import os
import re
import resource
import runpy
import subprocess
import sys
import tomllib
import warnings
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
# CPU seconds a `--help` may take in a fresh interpreter (imports only; under load the wall clock
# is longer, the CPU time is not). Starting any work (a simulation, a training run) exceeds it.
HELP_CPU_S = 20.0


def _mains() -> list[str]:
    """Modules (dotted) and scripts (paths) that run something under `if __name__ == "__main__"`."""
    found = []
    for base in ("parl", "parl_bench", "scripts", "docs/results"):
        for f in sorted((ROOT / base).rglob("*.py")):
            if re.search(r'^if __name__ == "__main__":', f.read_text(), re.M) is None:
                continue
            rel = f.relative_to(ROOT)
            if base in ("scripts", "docs/results"):
                found.append(str(rel))
            else:
                found.append(".".join(rel.with_suffix("").parts).removesuffix(".__main__"))
        if (ROOT / base / "__main__.py").is_file():   # `python -m <package>` without the guard
            found.append(base)
    return found


MAINS = _mains()


def _console_script(tmp_path: Path, name: str) -> Path:
    module, func = SCRIPTS[name].split(":")
    p = tmp_path / name
    p.write_text(f"#!{sys.executable}\nimport re, sys\nfrom {module} import {func}\n"
                 "if __name__ == '__main__':\n"
                 "    sys.argv[0] = re.sub(r'(-script\\.pyw|\\.exe)?$', '', sys.argv[0])\n"
                 f"    sys.exit({func}())\n")
    p.chmod(0o755)
    return p


def _run(cmd, env_extra=None, timeout=300):
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1", **(env_extra or {})}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    p = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=timeout)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return p, cpu


def test_every_main_is_found():
    # the finder itself: the commands the README names are among them
    for m in ("parl.main", "parl.report", "parl.export", "parl.replay.validation", "parl.replay.scripted", "parl_bench"):
        assert m in MAINS, m
    assert {"parl-train", "parl-report", "parl-export", "parl-validate"} <= set(SCRIPTS)


@pytest.mark.parametrize("name", sorted(SCRIPTS))
def test_console_scripts_answer_help_without_work(tmp_path, name):
    p, cpu = _run([str(_console_script(tmp_path, name)), "--help"])
    assert p.returncode == 0, p.stderr[-2000:]
    assert re.search(r"^usage:", p.stdout, re.M | re.I), p.stdout[:500]
    assert cpu < HELP_CPU_S, f"{name} --help took {cpu:.1f} CPU s: it started work"


def test_parl_train_help_lists_groups_presets_and_fields(tmp_path):
    p, _ = _run([str(_console_script(tmp_path, "parl-train")), "--help"])
    assert p.returncode == 0, p.stderr[-2000:]
    out = p.stdout
    conf = ROOT / "conf"
    for group in ("action", "algo", "logger", "task", "env", "eval", "tuned_set", "debug"):
        options = sorted(f.stem for f in (conf / group).glob("*.yaml"))
        line = next((ln for ln in out.splitlines() if ln.strip().startswith(f"{group}=")), None)
        assert line is not None, group
        for o in options:
            assert o in line, (group, o)
    for preset in sorted(f.stem for f in (conf / "experiment").glob("*.yaml")):
        assert re.search(rf"\b{preset}\b", out), preset
    for field in ("seed=", "budget.unit=", "budget.amount=", "eval.every=", "resume="):
        assert field in out, field
    # one page of what to type, then the reference of every field (from the dataclasses that declare them)
    page, _, fields = out.partition("Every field, its default and what it does")
    assert len(page.splitlines()) < 70
    from test_config_defaults_once import help_fields
    text = " ".join(fields.split())   # the help wraps docs over lines
    declared = help_fields()
    assert len(declared) > 40
    for key, _, doc in declared:   # each field with the doc its dataclass declares
        assert f" {key}=" in text and " ".join(doc.split()) in text, key


def test_parl_train_tab_completion(tmp_path):
    exe = _console_script(tmp_path, "parl-train")
    p, _ = _run([str(exe), "-sc", "install=bash"])
    assert p.returncode == 0, p.stderr[-2000:]
    assert "complete -o nospace -o default -F hydra_bash_completion parl-train" in p.stdout
    q, _ = _run([str(exe), "-sc", "query=bash"], {"COMP_LINE": "parl-train action="})
    assert q.returncode == 0, q.stderr[-2000:]
    assert set(q.stdout.split()) == {"action=apf", "action=tcp_pose", "action=tcp_vel", "action=vices"}
    q, _ = _run([str(exe), "-sc", "query=bash"], {"COMP_LINE": "parl-train experiment=eq"})
    assert {"experiment=equal_time", "experiment=equal_decisions"} <= set(q.stdout.split())


@pytest.mark.parametrize("target", [m for m in MAINS if m != "parl.main"])
def test_every_main_answers_help_without_work(target, monkeypatch):
    """In this process, as `python -m` / `python script.py` run it: argparse's help and SystemExit(0)
    before any work (a command that ignores --help would run and not exit 0 here, or fail)."""
    out = io.StringIO()
    script = target.endswith(".py")
    monkeypatch.setattr(sys, "argv", [target, "--help"])
    if script:
        monkeypatch.syspath_prepend(str(ROOT / Path(target).parent))
    with warnings.catch_warnings(), contextlib.redirect_stdout(out), pytest.raises(SystemExit) as e:
        warnings.simplefilter("ignore", RuntimeWarning)   # runpy: "found in sys.modules" for imported modules
        if script:
            runpy.run_path(str(ROOT / target), run_name="__main__")
        else:
            runpy.run_module(target, run_name="__main__", alter_sys=True)
    assert e.value.code in (0, None), f"{target} --help exited {e.value.code}"
    assert re.search(r"^usage:", out.getvalue(), re.M | re.I), (target, out.getvalue()[:500])
