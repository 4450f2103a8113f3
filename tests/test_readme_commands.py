"""Every command README.md documents runs: the commands of its ```bash blocks and of its inline
code spans are extracted, and each is exercised without starting work.

* parl-train / python -m parl.main: the configs its jobs compose (conf/, Hydra's compose API;
  every value of a sweep in one of them) validate (parl.config.compose); `hydra/<group>=<option>`
  names a file.
* any other command (a console script, `python -m <module>`, `python scripts/<file>.py`): run in
  this process with the README's arguments and `--help` appended; it exits 0 with its usage, and
  every `--option` the README passes is one its help lists (a renamed option fails); then run
  with the README's arguments as printed up to its argparse parse, which must accept them (a
  missing required option or a bad value fails), and stopped there.
* Run whole as printed elsewhere: the python blocks (below), the simulated-cell deploy commands
  (tests/test_franky_cell.py), `make test` (CI).
* make <target>: the Makefile has the target.
The README must list the entry point of each job (train, report, export, deploy, validate, bench)."""
from __future__ import annotations

import contextlib
import io
import re
import runpy
import shlex
import sys
import tomllib
import warnings
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
SCRIPTS = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
START = re.compile(r"^(?:\.venv/bin/)?(?:python -m \w|python scripts/\w|parl-[a-z]+\b|make [a-z]+$)")
JOBS = {"train": "parl-train", "report": "parl-report", "export": "parl-export", "deploy": "parl-deploy",
        "validate": "parl-validate", "bench": "python -m parl_bench"}


def readme_commands(text: str) -> list[str]:
    """Command lines of the ```bash blocks (continuations joined, comments dropped) and inline
    code spans that start like a command, in order, each once."""
    found = []
    for block in re.findall(r"^```bash\n(.*?)^```", text, re.M | re.S):
        for line in block.replace("\\\n", " ").splitlines():
            words = shlex.split(line, comments=True)
            if words:
                found.append(shlex.join(words))
    prose = re.sub(r"^```.*?^```", "", text, flags=re.M | re.S)
    for span in re.findall(r"`([^`\n]+)`", prose):
        found.append(span.strip())
    out = []
    for c in found:
        if START.match(c) and c not in out:
            out.append(c)
    return out


def target(words: list[str]) -> tuple[str, str, list[str]]:
    """(kind, module or script or make target, arguments) of one command's words."""
    if words[0] == "make":
        return "make", words[1], []
    if words[0].startswith("parl-"):
        if words[0] not in SCRIPTS:
            raise AssertionError(f"{words[0]}: no such console script in pyproject.toml")
        module = SCRIPTS[words[0]].split(":")[0].removesuffix(".__main__")
        return ("hydra" if module == "parl.main" else "module"), module, words[1:]
    words = words[1:]                                  # python / .venv/bin/python
    if words[0] == "-m":
        return ("hydra" if words[1] == "parl.main" else "module"), words[1], words[2:]
    return "script", words[0], words[1:]


def hydra_jobs(args: list[str]) -> list[list[str]]:
    """Override lists of jobs a parl.main command line starts, so that every value of a sweep
    (a=1,2 with -m) is in one of them (not the whole product: each value's checks are its own)."""
    multirun = "-m" in args or "--multirun" in args
    choices = []
    for a in args:
        if a.startswith("-") or a.startswith("hydra.") or a.startswith("resume="):
            continue                                   # flags, Hydra's own settings, a checkpoint's config
        if a.startswith("hydra/"):
            group, option = a.split("=", 1)
            assert (ROOT / "conf" / group / f"{option}.yaml").is_file(), a
            continue
        key, _, value = a.partition("=")
        values = value.split(",") if multirun and "," in value else [value]
        choices.append([f"{key}={v}" for v in values])
    n = max((len(c) for c in choices), default=1)
    return [[c[i % len(c)] for c in choices] for i in range(n)]


def run_help(kind: str, name: str, args: list[str], monkeypatch) -> str:
    """stdout of `<command> <args> --help`, run as python -m / python script.py run it."""
    out = io.StringIO()
    monkeypatch.setattr(sys, "argv", [name, *args, "--help"])
    if kind == "script":
        monkeypatch.syspath_prepend(str(ROOT / Path(name).parent))
    with warnings.catch_warnings(), contextlib.redirect_stdout(out), pytest.raises(SystemExit) as e:
        warnings.simplefilter("ignore", RuntimeWarning)   # runpy: "found in sys.modules"
        if kind == "script":
            runpy.run_path(str(ROOT / name), run_name="__main__")
        else:
            runpy.run_module(name, run_name="__main__", alter_sys=True)
    assert e.value.code in (0, None), f"{name} {' '.join(args)} --help exited {e.value.code}"
    return out.getvalue()


class _Parsed(Exception):
    """Raised by the patched parse_args once the command line has parsed."""


def parse_as_printed(kind: str, name: str, args: list[str], monkeypatch) -> None:
    """The command's own argument parser accepts the README's arguments as printed (required
    options present, values of the right type and choice), then stops before any work."""
    import argparse
    parse = argparse.ArgumentParser.parse_args

    def parse_then_stop(self, argv=None, namespace=None):
        raise _Parsed(parse(self, argv, namespace))

    monkeypatch.setattr(argparse.ArgumentParser, "parse_args", parse_then_stop)
    monkeypatch.setattr(sys, "argv", [name, *args])
    if kind == "script":
        monkeypatch.syspath_prepend(str(ROOT / Path(name).parent))
    err = io.StringIO()
    with warnings.catch_warnings(), contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        warnings.simplefilter("ignore", RuntimeWarning)
        try:
            if kind == "script":
                runpy.run_path(str(ROOT / name), run_name="__main__")
            else:
                runpy.run_module(name, run_name="__main__", alter_sys=True)
        except _Parsed:
            return
        except SystemExit as e:
            raise AssertionError(f"{name} {shlex.join(args)}: exit {e.code}: {err.getvalue()[-500:]}") from None
    raise AssertionError(f"{name} {shlex.join(args)}: ran without parsing its arguments with argparse")


COMMANDS = readme_commands(README.read_text())


def test_the_readme_lists_one_entry_point_per_job():
    table = README.read_text().split("## Commands", 1)[1].split("\n## ", 1)[0]
    for job, command in JOBS.items():
        assert re.search(rf"^\| {job} \| `{re.escape(command)}` \|", table, re.M), job
        assert any(c == command or c.startswith(command + " ") for c in COMMANDS), command


@pytest.mark.parametrize("command", COMMANDS)
def test_readme_command_runs(command, monkeypatch):
    kind, name, args = target(shlex.split(command))
    if kind == "make":
        assert re.search(rf"^{re.escape(name)}:", (ROOT / "Makefile").read_text(), re.M), command
    elif kind == "hydra":
        if "--help" in args or "-sc" in args:
            return                                     # Hydra's own flags: tests/test_entry_points.py
        from parl.config import compose
        for job in hydra_jobs(args):
            compose(job)                               # ConfigError naming the field otherwise
    else:
        usage = run_help(kind, name, args, monkeypatch)
        assert re.search(r"^usage:", usage, re.M | re.I), (command, usage[:300])
        for option in re.findall(r"(?<![\w-])--[a-z][\w-]*", " ".join(args)):
            assert re.search(rf"(?<![\w-]){re.escape(option)}(?![\w-])", usage), (command, option)
        if args:                                       # a bare name is the Commands table naming the job
            parse_as_printed(kind, name, args, monkeypatch)


def test_the_extraction_finds_commands_and_wrong_options_fail(monkeypatch):
    text = ("Run `python -m parl.report.paper A:a --out x` and `parl-train --help`.\n\n"
            "```bash\nparl-train -m action=apf,vices seed=0 \\\n    hydra/launcher=local2  # two jobs\n"
            "make test   # tests\n```\n")
    assert readme_commands(text) == ["parl-train -m action=apf,vices seed=0 hydra/launcher=local2", "make test",
                                     "python -m parl.report.paper A:a --out x", "parl-train --help"]
    kind, name, args = target(shlex.split(readme_commands(text)[0]))
    assert (kind, name) == ("hydra", "parl.main")
    assert hydra_jobs(args) == [["action=apf", "seed=0"], ["action=vices", "seed=0"]]
    # a renamed option is caught: --output is not among the report's options
    usage = run_help("module", "parl.report", ["runs/", "--output", "x"], monkeypatch)
    assert "--out" in usage and not re.search(r"(?<![\w-])--output(?![\w-])", usage)
    from parl.config_fields import ConfigError
    from parl.config import compose
    with pytest.raises(ConfigError):
        compose(["seed=-1"])
    # a missing required option is caught: the deploy example without --goal and --tool
    with pytest.raises(AssertionError, match="required: --goal, --tool"):
        parse_as_printed("module", "parl.deploy", ["ART", "--robot", "franky", "--host", "IP", "--safety", "cell.json",
                                                   "--dry-run"], monkeypatch)


PY_BLOCKS = re.findall(r"^```python\n(.*?)^```", README.read_text(), re.M | re.S)


@pytest.mark.parametrize("code", [pytest.param(c, marks=[pytest.mark.long] if "render_mode" in c else [],
                                               id=f"block{i}") for i, c in enumerate(PY_BLOCKS)])
def test_the_readmes_python_blocks_run(code, tmp_path):
    """Each ```python block of README.md runs as printed, in a fresh interpreter (one that renders
    a video: `make test-long`). A block that writes videos/ leaves a playable mp4 of >= 25 frames."""
    import subprocess
    assert len(PY_BLOCKS) >= 4
    p = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=600,
                       env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin", "OMP_NUM_THREADS": "1"})
    assert p.returncode == 0, f"{code}\n{p.stderr[-2000:]}"
    if '"videos"' in code:
        import imageio.v3 as iio
        videos = sorted((tmp_path / "videos").glob("*.mp4"))
        assert len(videos) == 1, list(tmp_path.rglob("*"))
        assert iio.immeta(videos[0])["fps"] == 25.0 and len(list(iio.imiter(videos[0]))) >= 25
