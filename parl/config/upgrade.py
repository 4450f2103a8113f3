"""An older run's stored config in today's fields (a run dir's config.yaml or checkpoint from an
earlier parl)."""
from __future__ import annotations

from omegaconf import DictConfig, open_dict

from parl.agents.learner import learner_choice


def upgrade_config(cfg: DictConfig) -> DictConfig:
    """An older config in today's fields: budget.unit=physics_steps, same amounts, for one written
    before budget.unit existed (top-level budget_physics_steps and eval.every_physics_steps); the
    learner as algo.name (and algo.cls) for one that named it by algo._target_ or not at all
    (parl.agents.learner.learner_choice)."""
    if "algo" in cfg:
        with open_dict(cfg):
            if "_target_" in cfg.algo or cfg.algo.get("name", None) is None:
                choice = learner_choice(cfg.algo)
                cfg.algo.pop("_target_", None)
                cfg.algo.update(choice)
    if "budget_physics_steps" in cfg and "budget" not in cfg:
        with open_dict(cfg):
            cfg.budget = {"unit": "physics_steps", "amount": int(cfg.budget_physics_steps)}
            del cfg["budget_physics_steps"]
            if "every_physics_steps" in cfg.eval:
                cfg.eval.every = int(cfg.eval.every_physics_steps)
                del cfg.eval["every_physics_steps"]
            cfg.setdefault("checkpoint_every_s", 0)
    return cfg
