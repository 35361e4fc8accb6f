"""Many runs of one trainer in one compiled program, sharded over the host devices.

Runs are split evenly over `jax.devices()` with `shard_map` (padded by repeating the last run when
they do not divide evenly, and to two runs per device under vmap; the padding is dropped from the
results). Within a device the runs go
through `vmap` or `lax.map`, as the trainer's `batch_mode` says (chosen by bench/train.py: vmap
helps REINFORCE; DQN's 128-row update gains nothing from vmap on CPU, so its runs go one after
another).
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, PartitionSpec

from gymlab.agents.base import Trainer


class BatchedTrainer:
    """`init(keys)` and `run_episodes(carries, n)` over a leading [runs] axis, jitted and sharded."""

    def __init__(self, trainer: Trainer, devices=None, batch_mode: str | None = None):
        self.trainer = trainer
        self.devices = list(devices) if devices is not None else jax.devices()
        self.batch_mode = batch_mode or trainer.batch_mode
        if self.batch_mode not in ("vmap", "map"):
            raise ValueError(f"batch_mode must be vmap or map, got {self.batch_mode!r}")
        self.mesh = Mesh(np.array(self.devices), ("runs",))
        self._init = self._sharded(lambda keys: self._per_device(trainer._init, keys))
        self._runs = {}

    def _per_device(self, fn, *args):
        if self.batch_mode == "vmap":
            return jax.vmap(fn)(*args)
        return jax.lax.map(lambda a: fn(*a), args)

    def _sharded(self, fn):
        spec = PartitionSpec("runs")
        return jax.jit(jax.shard_map(fn, mesh=self.mesh, in_specs=spec, out_specs=spec, check_vma=False))

    def _pad(self, tree):
        runs = jax.tree.leaves(tree)[0].shape[0]
        devices = len(self.devices)
        # vmap over a single run compiles to a different program (unbatched dots) whose float bits
        # differ; two or more runs per device give every run the same bits in any batch.
        per_device = max(-(-runs // devices), 2 if self.batch_mode == "vmap" else 1)
        extra = per_device * devices - runs
        if extra == 0:
            return tree, runs
        return jax.tree.map(lambda x: jnp.concatenate([x, jnp.repeat(x[-1:], extra, axis=0)]), tree), runs

    def init(self, keys: jax.Array) -> dict:
        """Carries of len(keys) runs, run r from keys[r]."""
        padded, runs = self._pad(jnp.asarray(keys))
        return jax.tree.map(lambda x: x[:runs], self._init(padded))

    def run_episodes(self, carries: dict, n: int) -> tuple[dict, dict]:
        """The next n episodes of every run: (carries, records with a leading [runs] axis)."""
        if n not in self._runs:
            step = functools.partial(self.trainer._run, n=n)
            self._runs[n] = self._sharded(lambda c: self._per_device(step, c))
        padded, runs = self._pad(carries)
        out = self._runs[n](padded)
        return jax.tree.map(lambda x: x[:runs], out)

    def policy_params(self, carries: dict) -> dict:
        """The per-run policy params (leading [runs] axis)."""
        return self.trainer.policy_params(carries)
