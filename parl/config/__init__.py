"""From a command line to a validated, typed run config, with every field checked up front.

One module a job:
  parl.config.command_line  compose (Hydra's compose API over conf/), the refused flags, every job
                            of a command line validated before Hydra creates a dir, typo messages
  parl.config.validation    validate / validated / run_config: a composed tree into the typed
                            RunConfig the run reads (once per job), and the rules across fields
  parl.config.parts         the env's parts built from the tree (task, gains, bounds, scales, the
                            interface and its fields): make_env's keyword arguments
  parl.config.upgrade       an older run's stored config in today's fields
  parl.config.learner_budget, parl.config.memory  the budget and memory rules validation applies

Validation errors are `ConfigError`s naming the field, the value and what is allowed; the entry
point turns them into one message and exit code 2 before anything is written under outputs/.
Every field is declared once, in its group's dataclass (parl.config_schema, parl.config_fields);
this package only reads those declarations. The names below are the package's API.
"""
from __future__ import annotations

from parl.config.command_line import NO_RUN_FLAGS, PICKLE_FLAGS, check_command_line, compose, hydra_typo, refused_flag
from parl.config.learner_budget import min_decisions, updates_per_batch, warmup_decisions
from parl.config.memory import learner_bytes, machine_bytes
from parl.config.parts import (STIFFNESS_MAX, check_action_fields, controller_gains, env_kwargs, interface_kwargs,
                               obs_scale, reference_bounds, task_config, task_type)
from parl.config.upgrade import upgrade_config
from parl.config.validation import RunConfig, check_complete, run_config, typed, validate, validated
from parl.config_fields import ConfigError
from parl.config_schema import store_defaults

__all__ = ["NO_RUN_FLAGS", "PICKLE_FLAGS", "check_command_line", "compose", "hydra_typo", "refused_flag",
           "min_decisions", "updates_per_batch", "warmup_decisions", "learner_bytes", "machine_bytes",
           "STIFFNESS_MAX", "check_action_fields", "controller_gains", "env_kwargs", "interface_kwargs", "obs_scale",
           "reference_bounds", "task_config", "task_type", "upgrade_config", "RunConfig", "check_complete",
           "run_config", "typed", "validate", "validated", "ConfigError"]

store_defaults()   # Hydra composes every config from the dataclasses' defaults (parl.config_schema)
