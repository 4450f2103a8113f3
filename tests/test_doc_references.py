"""Docs and comments point only inside the repository: no file a reader of it does not have (the
design notes and the paper source it was built from), no dotted parl name of a module or
attribute that does not exist, and no script path (scripts/..., docs/results/... .py or .sh) that
is not there: a study script moved beside its results takes every mention with it. Each check is
also run on a planted violation, so it can fail."""
import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUTSIDE = re.compile(r"SPEC-NOTES|pa-rl\.tex|\.\./shared|ARCHITECTURE\.md")
DOTTED = re.compile(r"(?<![\w/.])parl(?:\.[A-Za-z_][A-Za-z0-9_]*)+")
TEXT_SUFFIXES = {".py", ".md", ".yaml", ".yml", ".toml", ".ipynb", ".sh", ".txt", ""}
SCRIPT_PATH = re.compile(r"(?<![\w/.-])(?:scripts|docs/results)/[\w./-]+\.(?:py|sh)\b")
SELF = Path(__file__).name


def tracked_text_files(root: Path = ROOT, results: bool = False) -> list[Path]:
    """The tracked text files; docs/results/' pages (records of what older code printed) only with
    `results`, its scripts always."""
    out = subprocess.run(["git", "ls-files"], cwd=root, capture_output=True, text=True, check=True).stdout.split()
    files = [root / f for f in out if (root / f).suffix in TEXT_SUFFIXES
             and (results or not f.startswith("docs/results/") or f.endswith(".py"))]
    return [f for f in files if f.is_file() and f.name != SELF]


def outside_references(files) -> list[str]:
    return [f"{f}:{n}: {m.group(0)}" for f in files
            for n, line in enumerate(f.read_text(errors="replace").splitlines(), 1) for m in OUTSIDE.finditer(line)]


def resolves(name: str, root: Path = ROOT) -> bool:
    """A dotted name is a module of the tree, or a module plus a name it defines or imports."""
    parts = name.split(".")
    for i in range(len(parts), 0, -1):
        base = root.joinpath(*parts[:i])
        src = base.with_suffix(".py") if base.with_suffix(".py").is_file() else base / "__init__.py"
        if not src.is_file():
            continue
        if i == len(parts):
            return True
        a = re.escape(parts[i])
        return bool(re.search(rf"(def|class)\s+{a}\b|^\s*{a}\s*[:=]|^(from|import)\s.*\b{a}\b", src.read_text(), re.M))
    return False


def stale_names(files, root: Path = ROOT) -> list[str]:
    return [f"{f}:{n}: {m.group(0)}" for f in files
            for n, line in enumerate(f.read_text(errors="replace").splitlines(), 1)
            for m in DOTTED.finditer(line) if not resolves(m.group(0).rstrip("."), root)]


def missing_scripts(files, root: Path = ROOT) -> list[str]:
    return [f"{f}:{n}: {m.group(0)}" for f in files
            for n, line in enumerate(f.read_text(errors="replace").splitlines(), 1)
            for m in SCRIPT_PATH.finditer(line) if not (root / m.group(0)).is_file()]


def test_every_script_path_named_exists():
    # the results pages included: they say which script produced a committed result
    assert missing_scripts(tracked_text_files(results=True)) == []


def test_no_reference_to_files_outside_the_repository():
    assert outside_references(tracked_text_files()) == []


def test_every_dotted_parl_name_exists():
    # tests/ name missing modules on purpose (error paths); everything else must resolve
    assert stale_names([f for f in tracked_text_files() if "tests" not in f.relative_to(ROOT).parts]) == []


def test_the_checks_find_planted_violations(tmp_path):
    (tmp_path / "parl").mkdir()
    (tmp_path / "parl" / "__init__.py").write_text("")
    (tmp_path / "parl" / "real.py").write_text("def there():\n    pass\n")
    doc = tmp_path / "doc.md"
    doc.write_text("See SPEC-NOTES 3 and pa-rl.tex.\nparl.real.there works, parl.real.gone and parl.bench do not.\n")
    assert len(outside_references([doc])) == 2
    assert [s.split(": ")[1] for s in stale_names([doc], tmp_path)] == ["parl.real.gone", "parl.bench"]
    (tmp_path / "docs" / "results" / "study").mkdir(parents=True)
    (tmp_path / "docs" / "results" / "study" / "there.py").write_text("")
    doc.write_text("python scripts/gone.py, then docs/results/study/there.py (not outputs/scripts/x.py)\n")
    assert [s.split(": ")[1] for s in missing_scripts([doc], tmp_path)] == ["scripts/gone.py"]
