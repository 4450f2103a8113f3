"""parl: potential-field action representations for contact-rich RL.

Importing parl imports nothing else: the robot runtime (parl.deploy.runtime) loads only what it
uses. It makes `import parl` enough for `gymnasium.make("parl/PegInHole-v0")` without importing
gymnasium itself: if gymnasium is loaded already, the id is registered now; otherwise a finder on
sys.meta_path registers it right after gymnasium's first import finishes (by entry-point string,
so torch, TorchRL and MuJoCo load only when an env is made; parl.envs.gym)."""
import importlib.util as _importlib_util
import sys as _sys

GYM_ENV_ID = "parl/PegInHole-v0"
_GYM_ENTRY_POINT = "parl.envs.gym:PegInHoleGymEnv"


def register_gym_envs() -> None:
    """Register parl's gymnasium ids (idempotent). Imports gymnasium, not the env."""
    import gymnasium
    if GYM_ENV_ID not in gymnasium.registry:
        gymnasium.register(id=GYM_ENV_ID, entry_point=_GYM_ENTRY_POINT)


class _RegisterAfterGymnasiumImport:
    """A sys.meta_path finder that answers only for `gymnasium`: it hands the import to the other
    finders and wraps the found loader so that register_gym_envs() runs once the module is
    executed; then it takes itself off sys.meta_path."""

    @staticmethod
    def find_spec(name, path=None, target=None):
        if name != "gymnasium":
            return None
        _remove_hook()
        spec = _importlib_util.find_spec(name)   # the remaining finders, as a plain import would
        if spec is None or spec.loader is None or not hasattr(spec.loader, "exec_module"):
            return spec
        run = spec.loader.exec_module

        def exec_module(module):
            run(module)
            register_gym_envs()

        spec.loader.exec_module = exec_module   # this spec's own loader instance
        return spec


def _remove_hook() -> None:
    _sys.meta_path[:] = [f for f in _sys.meta_path if f is not _RegisterAfterGymnasiumImport]


if "gymnasium" in _sys.modules:
    register_gym_envs()
elif _RegisterAfterGymnasiumImport not in _sys.meta_path:
    _sys.meta_path.insert(0, _RegisterAfterGymnasiumImport)
