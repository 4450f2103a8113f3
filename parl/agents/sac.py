"""SAC from TorchRL parts, built from the env's specs so a new interface needs no code here."""
from __future__ import annotations

import torch
from tensordict.nn import InteractionType
from tensordict.nn.distributions import NormalParamExtractor
from torch import nn
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.modules import MLP, ProbabilisticActor
from torchrl.modules.distributions import TanhNormal
from torchrl.objectives import SACLoss, SoftUpdate, group_optimizers

from parl.agents.tensor_outputs import TensorOutputModule, TensorOutputValueOperator


def make_actor_critic(env, hidden_sizes=(256, 256)) -> tuple[ProbabilisticActor, TensorOutputValueOperator]:
    action_spec = env.action_spec_unbatched
    n_act = action_spec.shape[-1]
    net = nn.Sequential(MLP(num_cells=list(hidden_sizes), out_features=2 * n_act, activation_class=nn.ReLU),
                        NormalParamExtractor(scale_mapping="biased_softplus_1.0", scale_lb=1e-4))
    actor = ProbabilisticActor(
        module=TensorOutputModule(net, in_keys=["observation"], out_keys=["loc", "scale"]),
        spec=action_spec, in_keys=["loc", "scale"], distribution_class=TanhNormal,
        distribution_kwargs={"low": action_spec.space.low, "high": action_spec.space.high, "tanh_loc": False},
        default_interaction_type=InteractionType.RANDOM, return_log_prob=False)
    qvalue = TensorOutputValueOperator(module=MLP(num_cells=list(hidden_sizes), out_features=1, activation_class=nn.ReLU),
                           in_keys=["action", "observation"])
    with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
        td = env.fake_tensordict()
        actor(td)
        qvalue(td)
    return actor, qvalue


def make_sac(actor, qvalue, gamma: float, tau: float, lr: float, alpha_init: float = 1.0):
    loss = SACLoss(actor_network=actor, qvalue_network=qvalue, num_qvalue_nets=2, loss_function="l2",
                   delay_actor=False, delay_qvalue=True, alpha_init=alpha_init)
    loss.make_value_estimator(gamma=gamma)
    target_updater = SoftUpdate(loss, tau=tau)
    critic_params = list(loss.qvalue_network_params.flatten_keys().values())
    actor_params = list(loss.actor_network_params.flatten_keys().values())
    # fused: one kernel per parameter group instead of a Python loop over tensors (~5 % of an update)
    optimizer = group_optimizers(*(torch.optim.Adam(p, lr=lr, fused=True)
                                   for p in (actor_params, critic_params, [loss.log_alpha])))
    return loss, target_updater, optimizer


def sac_update(loss, target_updater, optimizer, batch) -> dict[str, float]:
    """One gradient step on actor, critics and temperature, then the target soft update."""
    out = loss(batch)
    total = out["loss_actor"] + out["loss_qvalue"] + out["loss_alpha"]
    optimizer.zero_grad(set_to_none=True)
    total.backward()
    optimizer.step()
    target_updater.step()
    return {"loss_actor": out["loss_actor"].item(), "loss_qvalue": out["loss_qvalue"].item(),
            "alpha": out["alpha"].item()}
