"""The `algo` fields of parl's SAC learner (algo=sac, algo=sac_torchrl): their one source of
defaults, ranges, choices and docs. Paper (Sec. Experiments, "Training Configuration"): 2x256 ReLU
actor and twin critics, batch 256, tau 0.005, one gradient step per decision; lr, gamma, buffer and
warm-up are per method (conf/tuned/<action>/base.yaml). A learner of its own declares its own
fields with its registration (parl.agents.registry.register(name, config=...)), usually a
subclass of this one."""
from __future__ import annotations

from dataclasses import dataclass
from typing import List, Optional

from parl.config_fields import AT_LEAST_1, NON_NEGATIVE, POSITIVE, ConfigError, Range, setting

# The choices of the learner's fields, declared here (no torch: composing a config stays light);
# parl.agents.sac and parl.agents.fast_sac build from them.
LOSSES = ("fast", "torchrl")
MATMUL_PRECISIONS = ("fp32", "bf16")
ACTIVATIONS = ("relu", "tanh", "elu")

# What the learner takes a success to be worth after it ends the episode (parl.training.success_value).
SUCCESS_VALUES = ("absorbing", "terminal")
COLLECTOR_BACKENDS = ("serial", "parallel")


@dataclass
class SACConfig:
    name: str = setting("sac", "the learner: a factory registered under this name, called as factory(algo, env, "
                        "device); a learner outside parl: algo.cls (README \"Adding a learner\")")
    cls: Optional[str] = setting(None, "dotted path (package.module.name) of a learner outside parl, imported and "
                                 "registered under algo.name")
    loss: str = setting("fast", "fast (parl's FastSACLoss, ~1.5x the stock loss's updates/s on CPU) | torchrl "
                        "(torchrl.objectives.SACLoss)", choices=LOSSES)
    matmul_precision: str = setting("fp32", "fp32 | bf16: bf16 autocast around the network matmuls only (loss=fast); "
                                    "pays only on CPUs with native bf16 (docs/performance.md)", choices=MATMUL_PRECISIONS)
    compile: bool = setting(False, "torch.compile the whole update step; measured no gain on CPU, meant for device=cuda")
    cudagraphs: bool = setting(False, "CUDA graphs of the update step (device=cuda only)")
    hidden_sizes: List[int] = setting([256, 256], "hidden units per layer of the actor and of each critic",
                                      Range(1, 1_000_000))
    activation: str = setting("relu", "hidden-layer nonlinearity of actor and critics", choices=ACTIVATIONS)
    critic_layer_norm: bool = setting(True, "LayerNorm after each hidden Linear of both critics (the paper's have none; "
                                      "docs/design.md \"Critic divergence\")", legacy=False)
    success_value: str = setting("absorbing", "what a success is worth after it ends the episode: absorbing (what the "
                                 "task pays at rest there, forever: Task.reward_at_rest) | terminal (value 0; "
                                 "docs/design.md \"Success value\"); any other end of an episode is terminal",
                                 choices=SUCCESS_VALUES, legacy="terminal")
    batch_size: int = setting(256, "transitions per gradient step", AT_LEAST_1)
    tau: float = setting(0.005, "target smoothing coefficient", Range(0.0, 1.0, lo_open=True))
    lr: float = setting(3.0e-4, "Adam learning rate for actor, critics and temperature", Range(0.0, 1.0, lo_open=True))
    gamma: float = setting(0.995, "discount per decision", Range(0.0, 1.0, hi_open=True))
    buffer_size: int = setting(200_000, "replay capacity in decisions", AT_LEAST_1)
    warmup_decisions: int = setting(30_000, "random-action decisions before learning starts", NON_NEGATIVE)
    warmup_fraction: Optional[float] = setting(None, "if set: warm-up = this fraction of the run's decisions, never "
                                               "below one batch; null: warmup_decisions x warmup_scale",
                                               Range(0.0, 1.0, hi_open=True))
    warmup_scale: float = setting(1.0, "fraction of warmup_decisions used (rounded): scales every method's tuned "
                                  "warm-up alike for budgets shorter than the paper's", POSITIVE)
    utd_ratio: float = setting(1.0, "gradient steps per collected decision", POSITIVE)
    frames_per_batch: int = setting(16, "decisions collected between update rounds", AT_LEAST_1)
    alpha_init: float = setting(1.0, "initial entropy temperature (auto-tuned towards -dim(A))", POSITIVE)
    num_envs: int = setting(1, "training envs collected from in parallel; 1: one env in-process (exact resume); > 1: "
                            "frames_per_batch a multiple of it, worker i seeded seed + i", Range(1, 1024))
    collector_backend: str = setting("serial", "with num_envs > 1: parallel (one process per env) | serial (all in "
                                     "this process)", choices=COLLECTOR_BACKENDS)

    def validate(self) -> None:
        if len(self.hidden_sizes) == 0:
            raise ConfigError(f"algo.hidden_sizes={list(self.hidden_sizes)}: need at least one layer of >= 1 units")
        if self.buffer_size < self.batch_size:
            raise ConfigError(f"algo.buffer_size={self.buffer_size}: must be >= algo.batch_size={self.batch_size} "
                              "(the replay buffer must hold one batch, or no gradient step is ever made)")
        if self.frames_per_batch % self.num_envs:
            raise ConfigError(f"algo.num_envs={self.num_envs}: must be an integer >= 1 dividing "
                              f"algo.frames_per_batch={self.frames_per_batch}")
        if self.matmul_precision == "bf16" and self.loss != "fast":
            raise ConfigError(f"algo.matmul_precision=bf16 needs algo.loss=fast (got algo.loss={self.loss!r})")
