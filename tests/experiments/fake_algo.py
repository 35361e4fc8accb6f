"""A tiny algorithm that follows the agents contract (docs/architecture.md), for fast runner tests.

Its "episodes" are random numbers drawn from the carry's key, and its "parameters" a weight vector
nudged each episode, so records and params depend on every chunk that came before.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp


@dataclasses.dataclass(frozen=True)
class Config:
    """Hyperparameters of the fake algorithm."""

    lr: float = dataclasses.field(default=0.1, metadata={"help": "step size"})
    epsilon: float = dataclasses.field(default=0.5, metadata={"help": "exploration in [0, 1]"})
    hidden: tuple[int, ...] = dataclasses.field(default=(4,), metadata={"help": "widths"})
    mode: str = dataclasses.field(default="a", metadata={"help": "a or b"})
    greedy: bool = dataclasses.field(default=True, metadata={"help": "a flag"})

    def __post_init__(self):
        if not self.lr > 0:
            raise ValueError(f"lr must be > 0, got {self.lr!r}")
        if not 0 <= self.epsilon <= 1:
            raise ValueError(f"epsilon must be in [0, 1], got {self.epsilon!r}")
        if self.mode not in ("a", "b"):
            raise ValueError(f"mode must be one of a, b; got {self.mode!r}")


class Trainer:
    """One run: init(key), run_episodes(carry, n), policy_params(carry), greedy_action(params, obs)."""

    def __init__(self, config: Config, env_id: str):
        self.config, self.env_id = config, env_id
        self.init = jax.jit(self._init)
        self.run_episodes = jax.jit(self._run, static_argnums=1)
        self.greedy_action = jax.jit(lambda params, obs: (obs @ params["w"] > 0).astype(jnp.int32))

    def _init(self, key):
        key, sub = jax.random.split(key)
        return {"key": key, "w": jax.random.normal(sub, (4,)), "steps": jnp.int32(0)}

    def _run(self, carry, n):
        def episode(carry, _):
            key, k_len, k_w = jax.random.split(carry["key"], 3)
            length = jax.random.randint(k_len, (), 5, 50, dtype=jnp.int32)
            w = carry["w"] + self.config.lr * jax.random.normal(k_w, (4,))
            steps = carry["steps"] + length
            rec = {"length": length, "return": length.astype(jnp.float32), "cum_steps": steps,
                   "loss": jnp.sum(w**2), "value_mean": jnp.mean(w), "finite": jnp.all(jnp.isfinite(w)),
                   "epsilon": jnp.float32(self.config.epsilon)}
            return {"key": key, "w": w, "steps": steps}, rec

        return jax.lax.scan(episode, carry, None, length=n)

    def policy_params(self, carry):
        return {"w": carry["w"]}


def make_trainer(config: Config, env_id: str) -> Trainer:
    return Trainer(config, env_id)


class BatchedTrainer:
    """All runs vmapped; counts run_episodes calls so tests can interrupt at a chosen chunk."""

    def __init__(self, trainer: Trainer):
        self.trainer = trainer
        self.init = jax.jit(jax.vmap(trainer._init))
        self._runs = {}
        self.calls = 0
        self.sizes: list[int] = []  # the n of every run_episodes call, in order
        self.before_chunk = None  # tests: a function called with the chunk index before it runs

    def run_episodes(self, carries, n):
        if self.before_chunk is not None:
            self.before_chunk(self.calls)
        self.calls += 1
        self.sizes.append(n)
        if n not in self._runs:
            self._runs[n] = jax.jit(jax.vmap(lambda c: self.trainer._run(c, n)))
        return self._runs[n](carries)
