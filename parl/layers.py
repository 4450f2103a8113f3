"""parl's layers, lowest first: a module may import modules of its own layer or of a layer below,
never one above, and no import cycle joins parl modules (tests/test_layers.py checks both on every
module, imports inside functions included). Imports sit at a module's head; one that waits inside
a function (an optional or heavy dependency a lighter module must not load, an import-order
constraint, a plugin loaded when named) is listed with its reason in tests/test_layers.py's
DEFERRED.

A module belongs to the layer of the longest prefix below that names it; the bare package name
names only the package's __init__. A new package or top-level module gets an entry here; one that
none names fails the test.

Why this order: what runs on the robot (control laws, interfaces' numpy half, the exported
network, deploy's runtime, a task's numpy rules) needs no training stack, and the runtime imports
no MuJoCo module (a task's rules module imports none; its scene, kernel and episode fill the
simulator, so tasks sit above it); the report reads run dirs (CSVs, config.yaml) and so sits below
the simulator, the envs and training;
the evaluation's episodes (parl.rollout: a policy run on the task's grid positions, measured) need
the envs but no training, and training, replay and the benchmarks all run them, so they form their
own layer between envs and training rather than a module of training (which replay would then
seem to need) or of parl.evaluation (the metrics, which sit below the simulator and must not run
envs);
what loads checkpoints and runs episodes from them (replay) sits on top, beside nothing it could
be imported by.
"""
from __future__ import annotations

LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    # the package itself, paths, provenance, the config dataclass builder, which code a config may
    # import and the plugin registry (name or dotted path -> class) of interfaces, learners and tasks
    ("base", ("parl", "parl.layers", "parl.paths", "parl.provenance", "parl.config_fields", "parl.code_trust",
              "parl.plugins")),
    ("control", ("parl.control",)),          # reference laws, bounds, gains (numpy, numba)
    ("measures", ("parl.evaluation", "parl.csv_schema")),   # per-episode metrics, their registry, the CSV columns, selection
    ("interfaces", ("parl.interfaces",)),    # action interfaces: numpy law, TorchRL transform
    # SAC's fields (a dataclass of settings, no torch): the report names conditions by their defaults
    # (parl.agents: the package's __init__ only, a docstring)
    ("learner fields", ("parl.agents", "parl.agents.sac_config")),
    ("report", ("parl.report",)),            # run dirs -> figures and tables
    ("agents", ("parl.agents",)),            # learners and the deterministic policy network
    ("sim", ("parl.sim",)),                  # MuJoCo robot scene, impedance controller, sensor, 1 kHz loop
    # tasks fill the simulator's world (scene, kernel, episode); their rules modules are numpy only,
    # what the robot runtime imports
    ("tasks", ("parl.tasks",)),
    ("deploy", ("parl.deploy",)),            # robot contract, runtime, safety, robots
    ("envs", ("parl.envs",)),                # TorchRL and gymnasium envs
    ("rollout", ("parl.rollout",)),          # a policy's evaluation episodes in an env, measured
    # the Hydra config (it validates every group, the training options included) and the loop
    ("training", ("parl.config", "parl.config_schema", "parl.training", "parl.main")),
    ("export", ("parl.export",)),            # checkpoint -> policy artifact
    ("replay", ("parl.replay",)),            # checkpoints and scripted policies run in episodes
    ("tools", ("parl.viz",)),                # stand-alone plots of the laws
)


def layer_of(module: str, layers=LAYERS) -> int | None:
    """Index in `layers` of the layer holding `module` (longest matching prefix); None if none does."""
    best, best_len = None, -1
    for i, (_, prefixes) in enumerate(layers):
        for p in prefixes:
            if (module == p or ("." in p and module.startswith(p + "."))) and len(p) > best_len:
                best, best_len = i, len(p)
    return best
