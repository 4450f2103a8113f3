"""TorchRL and gymnasium faces of the peg-in-hole task.

    from parl.envs import make_env, observation_keys
    env = make_env("apf", seed=0)        # TorchRL EnvBase: normalized actions in [-1, 1]
    td = env.reset()
    td["observation"]                     # the policy's input; observation_keys(env) lists the rest

Importing the package registers the gymnasium env `parl/PegInHole-v0` (numpy and gymnasium only;
parl.envs.gym; `import parl` alone does it as well). make_env, interface_transform, observation_keys
and ObservationKeys (parl.envs.factory) load torch, TorchRL and MuJoCo on first use. RecordVideo
(parl.envs.video) is gymnasium's, keeping every frame of an "rgb_array_list" env."""
from parl.envs.gym import register_envs
from parl.envs.video import RecordVideo

register_envs()

_FACTORY = ("make_env", "interface_transform", "observation_keys", "ObservationKeys")
__all__ = ["register_envs", *_FACTORY, "RecordVideo"]


def __getattr__(name: str):
    # lazy: `import parl.envs` (what gymnasium users import) stays free of torch and MuJoCo
    if name in _FACTORY:
        from parl.envs import factory
        return getattr(factory, name)
    raise AttributeError(f"module 'parl.envs' has no attribute {name!r}")
