"""make_env: base env + interface transform + the standard TorchRL transforms, from plain args."""
from __future__ import annotations

from torchrl.envs import CatTensors, Compose, RewardSum, StepCounter, TransformedEnv, InitTracker

from parl.interfaces import get_interface
from parl.interfaces.base import InterfaceTransform
from parl.envs.peg_in_hole import ObsScale, PegInHoleEnv, ReferenceBounds
from parl.sim.impedance import ImpedanceGains
from parl.sim.task import TaskConfig


def make_env(action: str = "apf", action_kwargs: dict | None = None, task: TaskConfig | None = None,
             gains: ImpedanceGains | None = None, bounds: ReferenceBounds | None = None,
             obs_scale: ObsScale | None = None, seed: int | None = None, concat_obs: bool = True) -> TransformedEnv:
    """The env the policy sees: normalized actions, one flat `observation` vector."""
    interface = get_interface(action, **(action_kwargs or {}))
    base = PegInHoleEnv(interface, task, gains, bounds, obs_scale, seed=seed)
    transforms = [InterfaceTransform(interface)]
    if concat_obs:
        transforms.append(CatTensors(in_keys=list(interface.obs_keys), out_key="observation", del_keys=False))
    transforms += [InitTracker(), StepCounter(), RewardSum()]
    return TransformedEnv(base, Compose(*transforms))
