"""REINFORCE with baseline and DQN as pure JAX functions, with trainers and batching over runs.

    algo = agents.get("dqn")                       # the module: .Config, .make_trainer, .make_train
    trainer = algo.make_trainer(algo.Config(), "CartPole-v0")
    carry, records = trainer.run_episodes(trainer.init(agents.run_key(seed, i)), n)

See docs/architecture.md (agents) for the contract.
"""

from __future__ import annotations

import importlib
from types import ModuleType

import jax

ALGORITHMS = ("dqn", "reinforce")


def get(name: str) -> ModuleType:
    """The algorithm module `name` ("dqn" or "reinforce"); ValueError naming the known ones."""
    if name not in ALGORITHMS:
        raise ValueError(f"unknown algorithm {name!r}; known: {', '.join(ALGORITHMS)}")
    return importlib.import_module(f"gymlab.agents.{name}")


def run_key(seed: int, i: int) -> jax.Array:
    """The raw uint32[2] PRNG key of run `i` of an experiment with `seed`: depends on (seed, i) only."""
    return jax.random.fold_in(jax.random.PRNGKey(seed), i)


__all__ = ["ALGORITHMS", "get", "run_key"]
