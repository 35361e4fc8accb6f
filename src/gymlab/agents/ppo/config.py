"""The hyperparameters of PPO (`ppo.Config`), validated, importable without JAX.

Names and defaults are CleanRL's `ppo.py` (its `Args`), so a CleanRL user reads them as they are.
"""

from __future__ import annotations

import dataclasses

from gymlab.agents.core import fields


@dataclasses.dataclass(frozen=True)
class Config:
    """Hyperparameters of PPO; defaults are CleanRL's ppo.py."""

    num_envs: int = fields.hp(4, "parallel environments per run, stepped inside the compiled program")
    num_steps: int = fields.hp(128, "steps per environment in each rollout (the rollout is num_envs x num_steps)")
    update_epochs: int = fields.hp(4, "epochs over each rollout")
    num_minibatches: int = fields.hp(4, "minibatches per epoch; must divide num_envs x num_steps")
    lr: float = fields.traced(2.5e-4, "learning rate of Adam (annealed linearly with anneal_lr)")
    anneal_lr: bool = fields.hp(True, "lr falls linearly to 0 over anneal_timesteps env steps, once per rollout")
    anneal_timesteps: int = fields.hp(
        500_000, "env steps (all envs of a run) of the annealing: CleanRL's total_timesteps; lr stays 0 after"
    )
    anneal_clip: bool = fields.hp(False, "clip_coef falls linearly to 0 with the lr (SB3's lin_ clip_range)")
    gamma: float = fields.traced(0.99, "discount factor gamma in [0, 1]")
    gae_lambda: float = fields.traced(0.95, "lambda of generalized advantage estimation, in [0, 1]")
    clip_coef: float = fields.traced(0.2, "surrogate clipping coefficient epsilon")
    clip_vloss: bool = fields.hp(True, "clip the value loss around the rollout's values, by clip_coef")
    norm_adv: bool = fields.hp(True, "normalise the advantages per minibatch (mean 0, unbiased std 1)")
    ent_coef: float = fields.traced(0.01, "coefficient of the entropy bonus")
    vf_coef: float = fields.traced(0.5, "coefficient of the value loss 0.5 (v - G)^2")
    max_grad_norm: float = fields.traced(0.5, "global gradient-norm clipping bound (torch clip_grad_norm_)")
    adam_eps: float = fields.traced(1e-5, "epsilon of Adam (CleanRL's 1e-5, not torch's default 1e-8)")
    hidden: tuple[int, ...] = fields.hp((64, 64), "hidden layer widths of the actor and of the critic (tanh)")
    bootstrap_on_truncation: bool = fields.hp(
        False, "at a time-limit truncation add gamma V(final obs) to the reward (SB3); False: a plain end (CleanRL)"
    )

    def __post_init__(self):
        for name in ("num_envs", "num_steps", "update_epochs", "num_minibatches", "anneal_timesteps"):
            fields.require(isinstance(getattr(self, name), int), f"{name} must be an int, got {getattr(self, name)!r}")
            fields.check_positive(name, getattr(self, name))
        batch = self.num_envs * self.num_steps
        fields.require(batch % self.num_minibatches == 0,
                       f"num_minibatches ({self.num_minibatches}) must divide num_envs x num_steps ({batch})")
        fields.require(not self.norm_adv or batch // self.num_minibatches > 1,
                       "norm_adv needs minibatches of at least 2 samples (an unbiased std)")
        fields.check_positive("lr", self.lr)
        fields.check_unit("gamma", self.gamma)
        fields.check_unit("gae_lambda", self.gae_lambda)
        fields.check_positive("clip_coef", self.clip_coef)
        fields.require(self.ent_coef >= 0, f"ent_coef must be >= 0, got {self.ent_coef!r}")
        fields.require(self.vf_coef >= 0, f"vf_coef must be >= 0, got {self.vf_coef!r}")
        fields.check_positive("max_grad_norm", self.max_grad_norm)
        fields.check_positive("adam_eps", self.adam_eps)
        fields.check_hidden("hidden", self.hidden)

    @property
    def batch_size(self) -> int:
        """Transitions per rollout: num_envs x num_steps."""
        return self.num_envs * self.num_steps

    @property
    def minibatch_size(self) -> int:
        """Transitions per minibatch."""
        return self.batch_size // self.num_minibatches
