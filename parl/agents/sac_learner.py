"""SAC behind the learner seam (parl.agents.learner): `make_sac_learner`, registered as the
learner `sac` (algo.name in conf/algo/sac.yaml and sac_torchrl.yaml).

The networks, the loss (FastSACLoss or TorchRL's SACLoss, algo.loss), the target updater and the
optimizer come from parl.agents.sac; this module holds them together and keeps the checkpoint
layout of the runs written before the seam existed (entries "loss" and "optimizer").
"""
from __future__ import annotations

import copy
from importlib import metadata

import torch
from tensordict import TensorDict

from parl.agents.deterministic import OUTPUT_DEFINITION, plain_policy
from parl.agents.registry import register
from parl.agents.sac_config import SACConfig
from parl.agents.sac import collection_policy, make_actor_critic, make_sac, sac_update


def _policy_sync(actor, policy):
    """Copies the learner's actor weights into the CPU policy (a no-op when they are one module)."""
    if policy is actor:
        return lambda: None
    src, dst = TensorDict.from_module(actor).data, TensorDict.from_module(policy).data

    def sync():
        dst.update_(src)
    return sync


class SACLearner:
    """Actor, twin critics, temperature and their update (see parl.agents.learner.Learner).

    The learner (networks, update) lives on `device`; `policy` is the actor on the CPU: the actor
    itself on a CPU learner, else a CPU copy synced by sync_policy (collection and evaluation stay
    on the CPU)."""

    def __init__(self, policy, actor, loss, target_updater, optimizer, hidden_sizes, activation: str):
        self.policy = policy
        self.actor = actor
        self.loss, self.target_updater, self.optimizer = loss, target_updater, optimizer
        self.collection_policy = collection_policy(policy)
        self.sync_policy = _policy_sync(actor, policy)
        self.hidden_sizes, self.activation = [int(h) for h in hidden_sizes], activation

    def update(self, batch) -> dict[str, torch.Tensor]:
        return sac_update(self.loss, self.target_updater, self.optimizer, batch)

    def state_dict(self) -> dict:
        return {"loss": self.loss.state_dict(), "optimizer": self.optimizer.state_dict()}

    def load_state_dict(self, state: dict) -> None:
        self.loss.load_state_dict(state["loss"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.sync_policy()

    def deterministic_policy(self):
        return plain_policy(self.policy)

    def export_description(self) -> dict:
        return {"output": OUTPUT_DEFINITION.format(torchrl=metadata.version("torchrl")),
                "hidden_sizes": self.hidden_sizes, "activation": self.activation}


@register("sac", config=SACConfig)
def make_sac_learner(algo, env, device: torch.device) -> SACLearner:
    """The learner `sac` (conf/algo/sac*.yaml): SAC with algo's networks (hidden_sizes, activation,
    critic_layer_norm),
    loss (loss, matmul_precision, compile, cudagraphs) and update (gamma, tau, lr, alpha_init)."""
    activation = algo.activation
    actor, qvalue = make_actor_critic(env, list(algo.hidden_sizes), activation, algo.critic_layer_norm)
    policy = actor
    if device.type != "cpu":
        actor, qvalue = copy.deepcopy(actor).to(device), qvalue.to(device)
    loss, target_updater, optimizer = make_sac(
        actor, qvalue, algo.gamma, algo.tau, algo.lr, algo.alpha_init, loss=algo.loss,
        matmul_precision=algo.matmul_precision, compile=algo.compile, cudagraphs=algo.cudagraphs)
    return SACLearner(policy, actor, loss, target_updater, optimizer, list(algo.hidden_sizes), activation)
