"""The hyperparameters of REINFORCE with baseline (`reinforce.Config`), validated, importable without JAX."""

from __future__ import annotations

import dataclasses

from gymlab.agents.core import fields


@dataclasses.dataclass(frozen=True)
class Config:
    """Hyperparameters of REINFORCE with baseline."""

    gamma: float = fields.traced(1.0, "discount factor gamma in [0, 1] (the study uses 1)")
    lr_policy: float = fields.traced(1e-3, "policy step size alpha_theta")
    lr_value: float = fields.traced(1e-3, "value (baseline) step size alpha_w")
    hidden: tuple[int, ...] = fields.hp((128,), "hidden layer widths of both the policy and the value network")
    entropy_coef: float = fields.traced(
        0.0, "weight of the policy's entropy bonus, beta * sum_t H(pi(.|S_t)) (0: the book's rule, the study's)",
        added_in="0.4.0",
    )
    optimizer: str = fields.hp("adam", "optimizer of both networks: adam or sgd")
    discount_policy_gradient: bool = fields.hp(
        True, "multiply the policy step at time t by gamma^t, as in the book (False: drop that factor)"
    )

    def __post_init__(self):
        fields.check_unit("gamma", self.gamma)
        fields.check_positive("lr_policy", self.lr_policy)
        fields.check_positive("lr_value", self.lr_value)
        fields.require(self.entropy_coef >= 0, f"entropy_coef must be >= 0, got {self.entropy_coef}")
        fields.check_hidden("hidden", self.hidden)
        fields.check_choice("optimizer", self.optimizer, ("adam", "sgd"))
