"""The hyperparameters of DQN (`dqn.Config`), validated, importable without JAX."""

from __future__ import annotations

import dataclasses

from gymlab.agents.core import fields


@dataclasses.dataclass(frozen=True)
class Config:
    """Hyperparameters of DQN; defaults are the study's CartPole-v0 values (PyTorch tutorial elsewhere)."""

    gamma: float = fields.traced(1.0, "discount factor gamma in [0, 1] (the study uses 1)")
    lr: float = fields.traced(1e-4, "learning rate of the Q-network optimizer")
    lr_decay_updates: int = fields.hp(0, "updates over which lr falls linearly to lr_end (0: constant lr)")
    lr_end: float = fields.traced(0.0, "final learning rate of the linear decay (with lr_decay_updates > 0)")
    hidden: tuple[int, ...] = fields.hp((64, 64), "hidden layer widths of the Q-network")
    batch_size: int = fields.hp(128, "transitions per sampled mini-batch; one gradient step per env step")
    memory_size: int = fields.hp(10_000, "capacity of the circular replay memory")
    sample_replacement: bool = fields.hp(
        False, "draw the mini-batch with replacement; False: without, as the tutorial's "
        "random.sample(memory, batch_size)"
    )
    learning_starts: int = fields.hp(0, "no updates before the memory holds max(batch_size, this) transitions")
    tau: float = fields.traced(0.005, "soft target update rate in (0, 1]: theta' <- tau theta + (1 - tau) theta'")
    target_update_every: int = fields.hp(
        1, "env steps between target updates (1 with tau < 1: soft; N with tau 1: hard)"
    )
    eps_start: float = fields.traced(0.9, "initial exploration rate epsilon")
    eps_end: float = fields.traced(0.05, "final exploration rate")
    eps_schedule: str = fields.hp(
        "exponential", "exponential: eps_start * eps_decay^step floored at eps_end; or linear"
    )
    eps_decay: float = fields.traced(0.999, "per-env-step factor of the exponential schedule, in (0, 1]")
    eps_linear_steps: int = fields.hp(10_000, "env steps of the linear schedule from eps_start to eps_end")
    loss: str = fields.hp("huber", "TD loss: huber (PyTorch SmoothL1Loss, beta 1) or mse")
    optimizer: str = fields.hp("adamw", "optimizer, computed as torch.optim does: adamw (AdamW), adam or sgd")
    amsgrad: bool = fields.hp(
        True, "AMSGrad variant of adam/adamw (torch's: max of the raw second moment), as the tutorial"
    )
    weight_decay: float = fields.traced(
        0.01, "weight decay as torch.optim applies it: adamw decoupled (AdamW's default 0.01), "
        "adam and sgd as L2 on the gradient"
    )
    grad_clip: str = fields.hp("value", "gradient clipping: value (per element, the tutorial's), norm (global) or none")
    grad_clip_max: float = fields.traced(100.0, "bound of the gradient clipping")
    double_q: bool = fields.hp(
        False, "Double DQN (van Hasselt 2016): the online net picks a', the target net values it"
    )
    bootstrap_on_truncation: bool = fields.hp(
        True, "bootstrap from Q(s') at time-limit truncation (only true termination stops it); False: stop at both"
    )

    def __post_init__(self):
        fields.check_unit("gamma", self.gamma)
        fields.check_positive("lr", self.lr)
        fields.require(self.lr_decay_updates >= 0, f"lr_decay_updates must be >= 0, got {self.lr_decay_updates}")
        fields.require(0 <= self.lr_end <= self.lr, f"lr_end must be in [0, lr], got {self.lr_end!r}")
        fields.check_hidden("hidden", self.hidden)
        fields.check_positive("batch_size", self.batch_size)
        fields.check_positive("memory_size", self.memory_size)
        fields.require(
            self.batch_size <= self.memory_size,
            f"batch_size must be <= memory_size ({self.memory_size}), got {self.batch_size}",
        )
        fields.require(self.learning_starts >= 0, f"learning_starts must be >= 0, got {self.learning_starts}")
        fields.require(0.0 < self.tau <= 1.0, f"tau must be in (0, 1], got {self.tau!r}")
        fields.check_positive("target_update_every", self.target_update_every)
        fields.check_unit("eps_start", self.eps_start)
        fields.check_unit("eps_end", self.eps_end)
        fields.check_choice("eps_schedule", self.eps_schedule, ("exponential", "linear"))
        fields.require(0.0 < self.eps_decay <= 1.0, f"eps_decay must be in (0, 1], got {self.eps_decay!r}")
        fields.check_positive("eps_linear_steps", self.eps_linear_steps)
        fields.check_choice("loss", self.loss, ("huber", "mse"))
        fields.check_choice("optimizer", self.optimizer, ("adamw", "adam", "sgd"))
        fields.require(self.weight_decay >= 0, f"weight_decay must be >= 0, got {self.weight_decay!r}")
        fields.check_choice("grad_clip", self.grad_clip, ("value", "norm", "none"))
        fields.check_positive("grad_clip_max", self.grad_clip_max)

    def epsilon(self, step):
        """Exploration rate after `step` environment steps."""
        from gymlab.agents.dqn import exploration  # JAX: only when a trainer traces it

        return exploration.epsilon_at(
            step, self.eps_start, self.eps_end, self.eps_decay, self.eps_schedule, self.eps_linear_steps
        )
