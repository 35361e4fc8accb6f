"""REINFORCE with baseline and DQN as pure JAX functions, with trainers and batching over runs.

    algo = agents.get("dqn")                       # .Config (no JAX), .make_trainer, .make_train, .module
    trainer = algo.make_trainer(algo.Config(), "CartPole-v0")
    carry, records = trainer.run_episodes(trainer.init(agents.run_key(seed, i)), n)

See docs/architecture.md (agents) for the contract. Importing this package does not import JAX.
"""

from __future__ import annotations

from typing import Any

from gymlab.agents.registry import ALGORITHMS, Algorithm, get


def run_key(seed: int, i: int) -> Any:
    """The raw uint32[2] PRNG key of run `i` of an experiment with `seed`: depends on (seed, i) only."""
    import jax

    return jax.random.fold_in(jax.random.PRNGKey(seed), i)


__all__ = ["ALGORITHMS", "Algorithm", "get", "run_key"]
