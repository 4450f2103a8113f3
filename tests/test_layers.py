"""Imports inside parl only point down the layer table (parl.layers) and form no cycle.

The import graph is read statically (ast) from every module under parl/, imports inside functions
included: a lazy import is still an arrow, it only hides a cycle until the call. Importing
`parl.a.b` also runs `parl.a`, so for the layer check a module depends on its target's packages and
on its own. Both detectors run on a planted package too, so each can fail.

A module's head shows what it needs: every import inside a function body (parl's own modules and
third-party ones alike, the standard library included) is listed in DEFERRED with its reason, and
an import the table does not list fails, as does an entry no import matches any more (that
detector runs on a planted package too)."""
from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

from parl.layers import LAYERS, layer_of

ROOT = Path(__file__).resolve().parents[1]


def modules(pkg_dir: Path) -> dict[str, Path]:
    """Dotted name -> file, for every module of the package rooted at pkg_dir."""
    out = {}
    for f in sorted(pkg_dir.rglob("*.py")):
        parts = list(f.relative_to(pkg_dir.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = f
    return out


def import_graph(pkg_dir: Path) -> dict[str, dict[str, int]]:
    """module -> {imported module of the package: first line importing it}. `from a import b`
    counts as importing a.b when b is a module, else a; a name that is no module resolves to its
    nearest enclosing module."""
    mods = modules(pkg_dir)
    root = pkg_dir.name

    def resolve(name: str) -> str | None:
        while name and name not in mods:
            name = name.rpartition(".")[0]
        return name or None

    graph: dict[str, dict[str, int]] = {}
    for mod, f in mods.items():
        package = mod if f.name == "__init__.py" else mod.rpartition(".")[0]
        targets: dict[str, int] = {}

        def add(name: str, line: int):
            t = resolve(name)
            if t is not None and t != mod:
                targets.setdefault(t, line)

        for node in ast.walk(ast.parse(f.read_text(), str(f))):
            if isinstance(node, ast.Import):
                for a in node.names:
                    if a.name == root or a.name.startswith(root + "."):
                        add(a.name, node.lineno)
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    up = package.split(".")[: len(package.split(".")) - node.level + 1]
                    base = ".".join(up + ([node.module] if node.module else []))
                else:
                    base = node.module or ""
                if not (base == root or base.startswith(root + ".")):
                    continue
                for a in node.names:
                    sub = f"{base}.{a.name}"
                    add(sub if sub in mods else base, node.lineno)
        graph[mod] = targets
    return graph


def cycles(graph: dict[str, dict[str, int]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, {}):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(found)


def _packages(mod: str) -> list[str]:
    parts = mod.split(".")
    return [".".join(parts[:i]) for i in range(1, len(parts))]


def layer_violations(graph: dict[str, dict[str, int]], layers=LAYERS) -> list[str]:
    """'a (layer) -> b (layer) line n' for each import of a higher layer, and each module no layer names."""
    out = []
    for mod in sorted(graph):
        lm = layer_of(mod, layers)
        if lm is None:
            out.append(f"{mod}: in no layer of parl.layers.LAYERS")
            continue
        deps = dict(graph[mod])
        for t, line in graph[mod].items():
            for p in _packages(t):
                deps.setdefault(p, line)
        for p in _packages(mod):
            deps.setdefault(p, 0)          # importing mod runs its packages first
        for t, line in sorted(deps.items()):
            lt = layer_of(t, layers)
            if lt is not None and lt > lm:
                out.append(f"{mod} ({layers[lm][0]}) -> {t} ({layers[lt][0]}) line {line}")
    return out


def test_no_import_cycle_inside_parl():
    assert cycles(import_graph(ROOT / "parl")) == []


def test_imports_only_point_down_the_layers():
    assert layer_violations(import_graph(ROOT / "parl")) == []


def test_the_report_loads_no_simulator_learner_or_training_stack():
    # the layer table keeps parl's own imports down; this checks what they pull in from outside
    code = ("import importlib, pkgutil, sys, parl.report\n"
            "for m in pkgutil.iter_modules(parl.report.__path__):\n"
            "    importlib.import_module('parl.report.' + m.name)\n"
            "heavy = {'torch', 'torchrl', 'tensordict', 'mujoco', 'gymnasium', 'hydra'}\n"
            "print(sorted(heavy & {k.split('.')[0] for k in sys.modules}))\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert p.returncode == 0, p.stderr[-2000:]
    assert p.stdout.split() == ["[]"], p.stdout


def test_every_layer_prefix_names_something():
    mods = set(modules(ROOT / "parl"))
    for name, prefixes in LAYERS:
        for p in prefixes:
            assert any(m == p or m.startswith(p + ".") for m in mods), (name, p)


def test_the_detectors_find_planted_violations(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "low").mkdir(parents=True)
    (pkg / "high").mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "low" / "__init__.py").write_text("")
    (pkg / "high" / "__init__.py").write_text("")
    # a cycle hidden in a function, and an upward import from low to high
    (pkg / "low" / "a.py").write_text("from pkg.low import b\n")
    (pkg / "low" / "b.py").write_text("def f():\n    from . import a\n    from pkg.high.c import thing\n")
    (pkg / "high" / "c.py").write_text("import pkg.low\nthing = 1\n")
    (pkg / "stray.py").write_text("")
    layers = (("base", ("pkg",)), ("low", ("pkg.low",)), ("high", ("pkg.high",)))
    g = import_graph(pkg)
    assert g["pkg.low.b"] == {"pkg.low.a": 2, "pkg.high.c": 3}
    assert cycles(g) == [["pkg.low.a", "pkg.low.b"]]
    assert layer_violations(g, layers) == ["pkg.low.b (low) -> pkg.high (high) line 3",
                                           "pkg.low.b (low) -> pkg.high.c (high) line 3",
                                           "pkg.stray: in no layer of parl.layers.LAYERS"]
    # fixed: the cycle and the arrow gone, the stray module named
    (pkg / "low" / "b.py").write_text("def f():\n    return 1\n")
    layers = (("base", ("pkg", "pkg.stray")), *layers[1:])
    g = import_graph(pkg)
    assert cycles(g) == [] and layer_violations(g, layers) == []


# -- imports inside functions ---------------------------------------------------------------------
# (module, what it imports) -> why the import waits for the call. "What it imports" is the module
# an import statement names: `import a.b` -> "a.b"; `from a.b import c` -> "a.b", or "a.b.c" where
# that is a module of parl (`from parl.evaluation import registry`); relative imports resolved.
# Every import inside a function body is listed, parl's own and third-party alike: a module's head
# shows what it needs, and what waits says why. The standard library never waits (it costs nothing
# at the head), so no entry names it. Kept reasons: an optional or heavy dependency that a lighter
# module must not pull in at import, an import-order constraint, or a plugin loaded when named.
_NUMPY_GYM = "`import parl.envs` (what gymnasium users import) loads numpy and gymnasium only; "
_GL = ("MuJoCo reads $MUJOCO_GL when it is imported: main picks the GL backend (pick_gl_backend) "
       "before anything imports mujoco (TorchRL does)")
_ENTRY = ("the entry point imports the training stack (torch) only once a job runs: --help, refusals and tab "
          "completion start without it")
_NO_TORCH = "torch: validating a config (parl.config) imports none, so a refused command line takes ~1 s; "
DEFERRED: dict[tuple[str, str], str] = {
    ("parl.config_schema", "parl.interfaces.base"): "numba (parl.control, the interfaces' laws): `import parl.main` "
                                                "stays light; composing a config and --help read the interfaces' "
                                                "config classes",
    ("parl.config_fields", "omegaconf"): "the field declarations are imported by the robot runtime's dataclasses "
                                         "(ObsScale), which loads no OmegaConf",
    ("parl.config_fields", "omegaconf.errors"): "the same: only build_dataclass needs OmegaConf",
    ("parl", "gymnasium"):
        "`import parl` imports nothing else: the gym id registers when gymnasium itself loads",
    ("parl.agents.cpu_bf16", "parl.agents.learner"):
        "torch: the CPU-flag reader (cpu_flags, has_native_bf16; parl_bench's header) loads without it",
    ("parl.agents.deterministic", "tensordict.nn.distributions"):
        "TensorDict: the robot runtime builds its network here with torch alone (tests/test_export.py)",
    ("parl.agents.deterministic", "torchrl.modules.distributions"):
        "TorchRL: the robot runtime builds its network here with torch alone (tests/test_export.py)",
    ("parl.agents.learner", "torch"): _NO_TORCH + "only building a learner needs it",
    ("parl.agents.device", "torch"): _NO_TORCH + "only resolving the learner device needs it",
    ("parl.config.validation", "torch"): _NO_TORCH + "only device=cuda asks whether torch sees a GPU",
    ("parl.interfaces.base", "torch"): _NO_TORCH + "a tensor argument means torch is loaded already",
    ("parl.deploy.franky_cell", "franky_sim"): "optional: franky-sim (the robot extra)",
    ("parl.deploy.franky_cell", "franky_sim.mujoco_simulator"): "optional: franky-sim (the robot extra)",
    ("parl.deploy.franky_cell", "franky_sim.franka_robot_protocol"): "optional: franky-sim (the robot extra)",
    ("parl.deploy.franky_robot", "franky"): "optional: franky (the robot extra)",
    ("parl.deploy.franky_robot", "parl.sim.impedance"):
        "MuJoCo, numba: only law='parl' runs parl's impedance kernel; franky's own law needs neither",
    ("parl.envs", "parl.envs.factory"): "torch, TorchRL, MuJoCo: " + _NUMPY_GYM + "make_env on first use",
    ("parl.envs.gym", "parl.config_fields"): "omegaconf: " + _NUMPY_GYM + "dict configs are built with the env",
    ("parl.envs.gym", "parl.envs.factory"): "torch, TorchRL, MuJoCo: " + _NUMPY_GYM + "loaded with the env",
    ("parl.envs.gym", "parl.control.reference"): "numba: " + _NUMPY_GYM + "loaded with the env",
    ("parl.envs.gym", "parl.tasks.peg_in_hole"): "numba: " + _NUMPY_GYM + "loaded with the env",
    ("parl.envs.gym", "parl.sim.impedance"): "MuJoCo, numba: " + _NUMPY_GYM + "loaded with the env",
    ("parl.envs.gym", "parl.sim.camera"): "MuJoCo: " + _NUMPY_GYM + "loaded when a frame is rendered",
    ("parl.envs.gym", "mujoco"): "MuJoCo: " + _NUMPY_GYM + "loaded when a frame is rendered",
    ("parl.envs.gym", "mujoco.egl"): "the GL backend found at run time: only the chosen one is imported",
    ("parl.envs.gym", "mujoco.osmesa"): "the GL backend found at run time: only the chosen one is imported",
    ("parl.interfaces", "parl.interfaces.transform"):
        "TorchRL: the numpy reference laws (the robot runtime's) import without it; InterfaceTransform on first use",
    ("parl.replay.critic", "torch"): "torch: the default bound check reads run dirs only; --returns loads the learner",
    ("parl.replay.critic", "tensordict"): "TensorDict: the default bound check reads run dirs only; --returns needs it",
    ("parl.replay.critic", "parl.training.checkpoint"):
        "torch: the default bound check reads run dirs only; --returns loads the learner",
    ("parl.replay.episodes", "parl.training.checkpoint"):
        "torch: a bad argument or a run dir without checkpoint.pt is refused before torch loads",
    ("parl.replay.episodes", "parl.envs.factory"): "torchrl: loaded with the run's policy, after the arguments are checked",
    ("parl.replay.video", "torchrl.envs.utils"): _GL,
    ("parl.replay.video", "mujoco"): _GL,
    ("parl.replay.video", "parl.sim.camera"): _GL,
    ("parl.replay.video", "imageio.v2"): "optional: MP4 through imageio (a PNG sequence without it)",
    ("parl.replay.video", "imageio_ffmpeg"): "optional: MP4 through imageio-ffmpeg (a PNG sequence without it)",
    ("parl.replay.video", "matplotlib.image"): "the PNG-sequence fallback only (imageio missing)",
    ("parl.report.__main__", "parl.report.statistics"):
        "pandas, rliable: the report core imports neither (tests/test_statistics.py); statistics are skipped without them",
    ("parl.report.critic_bound", "parl.interfaces"):
        "torch (parl.interfaces.base): the report layer loads no torch (test_the_report_loads_no_...)",
    ("parl.report.summary", "scipy.stats"):
        "scipy.stats: about 1 s to import, more than the rest of the report core; one statistic uses it",
    ("parl.tasks.base", "parl.sim.world"):
        "MuJoCo: the task contract is numpy only (the robot runtime imports it); a task's simulator on demand",
    ("parl.tasks.base", "parl.evaluation.registry"):
        "numba (parl.evaluation.metrics' kernels): the task contract is numpy only; metrics register with a task",
    ("parl.tasks.registry", "parl.tasks.peg_in_hole.task"):
        "plugin: parl's own task registers when a task is looked up (its MuJoCo side stays out of the registry)",
    ("parl.tasks.registry", "parl.tasks.peg_in_hole.rules"):
        "plugin: peg-in-hole's observer (numpy only) registers when an observer is looked up",
    ("parl.tasks.registry", "parl.tasks.surface_following.target"):
        "plugin: surface following's observer (numpy only) registers when an observer is looked up",
    ("parl.training.checkpoint", "parl.config"):
        "MuJoCo, numba: checkpoint files are read, written and converted with torch alone; build_policy builds the env",
    ("parl.training.checkpoint", "parl.envs.factory"):
        "TorchRL, MuJoCo: checkpoint files are read, written and converted with torch alone; build_policy builds the env",
    ("parl.training.loggers", "torchrl.record.loggers"):
        "TorchRL: parl.config reads the backend names (BACKENDS, WANDB_MODES) without it",
    ("parl.training.sweep_stop", "joblib.externals.loky"):
        "optional: joblib comes with Hydra's joblib launcher; the basic launcher has no workers",
    ("parl.viz.field", "matplotlib.backends.backend_agg"): "matplotlib: the field arithmetic is numpy; plot_apf_field draws",
    ("parl.viz.field", "matplotlib.colors"): "matplotlib: the field arithmetic is numpy; plot_apf_field draws",
    ("parl.viz.field", "matplotlib.figure"): "matplotlib: the field arithmetic is numpy; plot_apf_field draws",
    ("parl.viz.field", "matplotlib.patches"): "matplotlib: the field arithmetic is numpy; plot_apf_field draws",
    # the configuration modules another change rewrites (#49): their imports as they stand
    ("parl.main", "parl.config"): _ENTRY,
    ("parl.main", "parl.training.checkpoint"): _ENTRY,
    ("parl.main", "parl.training.loop"): _ENTRY,
}


def deferred_imports(pkg_dir: Path) -> dict[tuple[str, str], int]:
    """(module, what it imports) -> first line, for every import statement inside a function body
    (DEFERRED's key); imports at module level (in a try or an if included) are not deferred."""
    mods = modules(pkg_dir)
    root = pkg_dir.name
    out: dict[tuple[str, str], int] = {}
    for mod, f in mods.items():
        package = mod if f.name == "__init__.py" else mod.rpartition(".")[0]

        def visit(node, in_function: bool):
            for child in ast.iter_child_nodes(node):
                inside = in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
                if in_function and isinstance(child, ast.Import):
                    for a in child.names:
                        out.setdefault((mod, a.name), child.lineno)
                elif in_function and isinstance(child, ast.ImportFrom):
                    if child.level:
                        up = package.split(".")[: len(package.split(".")) - child.level + 1]
                        base = ".".join(up + ([child.module] if child.module else []))
                    else:
                        base = child.module or ""
                    for a in child.names:
                        sub = f"{base}.{a.name}"
                        internal = base == root or base.startswith(root + ".")
                        out.setdefault((mod, sub if internal and sub in mods else base), child.lineno)
                visit(child, inside)

        visit(ast.parse(f.read_text(), str(f)), False)
    return out


def deferred_table_problems(found: dict[tuple[str, str], int], table: dict[tuple[str, str], str]) -> list[str]:
    """What is wrong with `table` against the deferred imports `found`: an import it does not list,
    an entry no import matches, an entry without a reason."""
    out = [f"{m} line {line}: `{name}` is imported inside a function; move it to the module's head or "
           f"list ({m!r}, {name!r}) in DEFERRED with why it waits" for (m, name), line in sorted(found.items())
           if (m, name) not in table]
    out += [f"DEFERRED lists ({m!r}, {name!r}), which no function imports any more" for m, name in sorted(table)
            if (m, name) not in found]
    out += [f"DEFERRED ({m!r}, {name!r}) has no reason" for (m, name), why in sorted(table.items())
            if not (isinstance(why, str) and why.strip())]
    return out


def test_every_import_inside_a_function_is_listed_with_its_reason():
    assert deferred_table_problems(deferred_imports(ROOT / "parl"), DEFERRED) == []


def test_the_deferred_import_detector_finds_a_planted_one(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("import json\n")                       # at the head: not deferred
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "sub" / "leaf.py").write_text("try:\n    import numpy\nexcept ImportError:\n    numpy = None\n")
    (pkg / "sub" / "user.py").write_text(
        "import os\n\n"
        "def f():\n    from . import leaf\n    import numpy.linalg\n    return leaf\n\n"
        "class C:\n    def g(self):\n        from pkg.sub.leaf import numpy\n        from os.path import join\n")
    found = deferred_imports(pkg)
    assert found == {("pkg.sub.user", "pkg.sub.leaf"): 4, ("pkg.sub.user", "numpy.linalg"): 5,
                     ("pkg.sub.user", "os.path"): 11}
    table = {("pkg.sub.user", "pkg.sub.leaf"): "a reason", ("pkg.sub.user", "numpy.linalg"): "a reason",
             ("pkg.sub.user", "os.path"): "a reason"}
    assert deferred_table_problems(found, table) == []
    # an unlisted one, a stale entry and an entry without a reason each fail
    del table[("pkg.sub.user", "os.path")]
    table[("pkg.sub.user", "json")] = "gone"
    table[("pkg.sub.user", "numpy.linalg")] = " "
    assert deferred_table_problems(found, table) == [
        "pkg.sub.user line 11: `os.path` is imported inside a function; move it to the module's head or "
        "list ('pkg.sub.user', 'os.path') in DEFERRED with why it waits",
        "DEFERRED lists ('pkg.sub.user', 'json'), which no function imports any more",
        "DEFERRED ('pkg.sub.user', 'numpy.linalg') has no reason"]
