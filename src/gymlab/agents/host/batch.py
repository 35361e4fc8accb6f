"""What the batched host loops (`dqn.DQNHostLoop`, `reinforce.ReinforceHostLoop`) share: Gymnasium envs per
run, seeds from keys, carries padded to `core.batch.BatchedTrainer`'s device layout. Imports no trainer module,
so the loops and `trainers` (which makes them) import it without a circle.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
import numpy as np


def key_to_seed(key: jax.Array) -> int:
    """A raw uint32[2] PRNG key as the 64-bit integer seed of `env.reset(seed=...)`."""
    hi, lo = (int(x) for x in np.asarray(key, dtype=np.uint32))
    return (hi << 32) | lo


def seed_to_key(seed: int) -> jax.Array:
    """The raw key back from `key_to_seed` (for environments written on gymlab's JAX envs)."""
    return jnp.array([(seed >> 32) & 0xFFFFFFFF, seed & 0xFFFFFFFF], jnp.uint32)


class HostLoop:
    """Base of the batched host loops: carries padded to the device layout of `batch.BatchedTrainer`
    (whose init and sharding it uses), one Gymnasium env per run, kept between chunks."""

    def __init__(self, trainer: Any, devices=None):
        from gymlab.agents.core.batch import BatchedTrainer

        self.trainer = trainer
        self._batch = BatchedTrainer(trainer, devices)
        self._envs: list[Any] = []

    def init(self, keys: jax.Array) -> dict:
        """Carries of len(keys) runs, run r from keys[r] (the compiled trainer's init)."""
        return self._batch.init(keys)

    def policy_params(self, carries: dict) -> dict:
        """The per-run policy params (leading [runs] axis)."""
        return self.trainer.policy_params(carries)

    def compile(self, fn):
        """`fn` of one run, jitted over a leading [runs] axis of every argument and result."""
        return self._batch._sharded(lambda *args: self._batch._per_device(fn, *args))

    def pad(self, carries: dict) -> tuple[dict, int, int]:
        """(carries padded to the device layout, real runs, padded runs)."""
        padded, runs = self._batch._pad(carries)
        return padded, runs, int(jax.tree.leaves(padded)[0].shape[0])

    def envs(self, runs: int) -> list[Any]:
        """One Gymnasium env per run (made once, reset with a seed at every episode start)."""
        while len(self._envs) < runs:
            self._envs.append(self.trainer.make_env())
        return self._envs[:runs]

    def reset(self, env: Any, key: np.ndarray) -> np.ndarray:
        """The first observation of an episode seeded by the raw key `key`, as float32."""
        obs, _ = env.reset(seed=key_to_seed(key))
        return np.asarray(obs, np.float32)

    def step(self, env: Any, action: int) -> tuple[np.ndarray, float, bool, bool]:
        """(obs, reward, terminated, truncated) of one step; truncated only when not terminated."""
        obs, reward, terminated, truncated, _ = env.step(int(action) + self.trainer.info.action_start)
        return np.asarray(obs, np.float32), float(reward), bool(terminated), bool(truncated) and not terminated

    def close(self) -> None:
        """Close the Gymnasium envs."""
        for env in self._envs:
            env.close()
        self._envs = []


def unpad(tree: Any, runs: int) -> Any:
    """The first `runs` entries of every leaf."""
    return jax.tree.map(lambda x: x[:runs], tree)
