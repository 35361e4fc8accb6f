"""Many runs of one trainer in one compiled program, sharded over the host devices.

Runs are split evenly over `jax.devices()` with `shard_map` (padded by repeating the last run when
they do not divide evenly; the padding is dropped from the results). Within a device the runs go
through `vmap` or `lax.map`, as the trainer's `batch_mode` says (chosen by bench/train.py: vmap
helps REINFORCE; DQN's 128-row update gains nothing from vmap on CPU, so its runs go one after
another). Under vmap the runs go in groups of a fixed width, `VMAP_GROUP`, one group after another:
XLA compiles a vmap of another width to other matmul kernels whose float rounding differs, so a
fixed width is what makes a run's bits the same whether 1, 5 or 20 runs share the program. A trainer
with a `run_device(carries, n, group)` method runs a device's runs itself (REINFORCE regroups them).
With `block_runs`, many runs go through one smaller program a block at a time (a sweep's rungs).
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
from jax import lax
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from gymlab.agents.core.trainer import Trainer

RUNS_AXIS = PartitionSpec("runs")  # every batched array is split over the mesh's one axis, by run
VMAP_GROUP = 5  # runs per vmap: 20 runs fill 2 groups per device on 2 devices with no padding


class BatchedTrainer:
    """`init(keys)` and `run_episodes(carries, n)` over a leading [runs] axis, jitted and sharded."""

    def __init__(self, trainer: Trainer, devices=None, batch_mode: str | None = None, block_runs: int | None = None):
        self.trainer = trainer
        self.devices = list(devices) if devices is not None else jax.devices()
        self.batch_mode = batch_mode or trainer.batch_mode
        if self.batch_mode not in ("vmap", "map"):
            raise ValueError(f"batch_mode must be vmap or map, got {self.batch_mode!r}")
        self.mesh = Mesh(np.array(self.devices), ("runs",))
        # every chunk's input is put in this one layout: jit compiles anew for each layout it is given, and
        # init's replicated carries, a chunk's sharded outputs and a checkpoint's host arrays are three
        self._runs_layout = NamedSharding(self.mesh, RUNS_AXIS)
        if self.batch_mode == "vmap":  # one group's program for every group: see `init`
            self._init_group = jax.jit(jax.vmap(trainer._init))
        else:
            self._init = self._sharded(lambda keys: self._per_device(trainer._init, keys))
        self._runs = {}
        # With block_runs, more runs than a block go through one block's program a block at a time (the
        # rest as one smaller call): a sweep's rungs of 270, 90 and 30 runs then share one compiled program.
        self.block = self._padded_size(block_runs) if block_runs else None

    def _per_device(self, fn, *args):
        if self.batch_mode == "vmap":  # groups of VMAP_GROUP runs (the padding makes the count a multiple)
            n = jax.tree.leaves(args)[0].shape[0]
            grouped = jax.tree.map(lambda x: x.reshape(n // VMAP_GROUP, VMAP_GROUP, *x.shape[1:]), args)
            out = map_groups(lambda a: jax.vmap(fn)(*a), grouped)
            return jax.tree.map(lambda x: x.reshape(n, *x.shape[2:]), out)
        return map_groups(lambda a: fn(*a), args)

    def _sharded(self, fn):
        return jax.jit(jax.shard_map(fn, mesh=self.mesh, in_specs=RUNS_AXIS, out_specs=RUNS_AXIS, check_vma=False))

    def _padded_size(self, runs: int) -> int:
        per_device = -(-runs // len(self.devices))
        if self.batch_mode == "vmap":  # whole groups of VMAP_GROUP runs on every device
            per_device = -(-per_device // VMAP_GROUP) * VMAP_GROUP
        return per_device * len(self.devices)

    def _pad(self, tree):
        runs = jax.tree.leaves(tree)[0].shape[0]
        extra = self._padded_size(runs) - runs
        if extra == 0:
            return tree, runs
        return jax.tree.map(lambda x: jnp.concatenate([x, jnp.repeat(x[-1:], extra, axis=0)]), tree), runs

    def init(self, keys: jax.Array) -> dict:
        """Carries of len(keys) runs, run r from keys[r] (under vmap, or in blocks, on the host).

        Under vmap, one group's program initialises every group, one call each: XLA compiles a loop over
        several groups with other vector code than one group alone, and on some CPUs (an AVX2 EPYC; not
        with `--xla_cpu_max_isa=AVX`, no FMA) a weight's last bit then depended on how many groups a
        device held.
        """
        keys = jnp.asarray(keys)
        if self.batch_mode != "vmap":
            if self._blocked(keys):  # (vmap groups share one program already)
                return self._by_blocks(self.init, keys)
            padded, runs = self._pad(keys)
            return _unpad(self._init(padded), runs)
        runs = keys.shape[0]
        padded = jnp.concatenate([keys, jnp.repeat(keys[-1:], -runs % VMAP_GROUP, axis=0)])
        # joined on the host: a device concatenate would compile anew for every number of groups
        groups = [jax.device_get(self._init_group(padded[i:i + VMAP_GROUP]))
                  for i in range(0, padded.shape[0], VMAP_GROUP)]
        return _unpad(jax.tree.map(lambda *g: np.concatenate(g), *groups), runs)

    def run_episodes(self, carries: dict, n: int) -> tuple[dict, dict]:
        """The next n episodes of every run: (carries, records with a leading [runs] axis)."""
        if self._blocked(carries):
            return self._by_blocks(lambda c: self.run_episodes(c, n), carries)
        if n not in self._runs:
            run_device = getattr(self.trainer, "run_device", None)
            if self.batch_mode == "vmap" and run_device is not None:  # the trainer groups its runs itself
                self._runs[n] = self._sharded(lambda c: run_device(c, n, VMAP_GROUP))
            else:
                step = functools.partial(self.trainer._run, n=n)
                self._runs[n] = self._sharded(lambda c: self._per_device(step, c))
        padded, runs = self._pad(carries)
        return _unpad(self._runs[n](jax.device_put(padded, self._runs_layout)), runs)

    def _blocked(self, tree) -> bool:
        return self.block is not None and jax.tree.leaves(tree)[0].shape[0] > self.block

    def _by_blocks(self, fn, tree):
        """`fn` of `tree` a block of runs at a time, the rest in one call; joined on the host (a run's bits do
        not depend on the runs beside it, so they are those of one call over all)."""
        host = jax.device_get(tree)
        runs = jax.tree.leaves(host)[0].shape[0]
        parts = [jax.device_get(fn(jax.tree.map(lambda x: x[i:i + self.block], host)))
                 for i in range(0, runs, self.block)]
        return jax.tree.map(lambda *p: np.concatenate(p), *parts)

    def policy_params(self, carries: dict) -> dict:
        """The per-run policy params (leading [runs] axis)."""
        return self.trainer.policy_params(carries)


def _unpad(tree, runs: int):
    """The first `runs` entries of every leaf; `tree` itself when nothing was padded (slicing every leaf
    would dispatch, and at start-up compile, one small program per leaf shape)."""
    if jax.tree.leaves(tree)[0].shape[0] == runs:
        return tree
    return jax.tree.map(lambda x: x[:runs], tree)


def map_groups(fn, xs):
    """`lax.map(fn, xs)` over the leading axis (a device's runs, or groups of them), in a loop whose trip
    count XLA cannot read off.

    XLA turns a loop over a single item into straight code and fuses it anew; on some CPUs (an AVX2
    EPYC) that rounds differently, so a device holding one run (or group) gave other bits than one
    holding two. So the loop never sees one item (a spare copy of the last rides along, never computed)
    and its count sits behind an optimization barrier: one body, compiled alike for any count.
    """
    n = jax.tree.leaves(xs)[0].shape[0]
    count = lax.optimization_barrier(jnp.int32(n))
    xs = jax.tree.map(lambda x: jnp.concatenate([x, x[-1:]]), xs)  # never size 1: see above
    shapes = jax.eval_shape(fn, jax.tree.map(lambda x: x[0], xs))
    out = jax.tree.map(lambda s: jnp.zeros((n + 1, *s.shape), s.dtype), shapes)

    def body(i, out):
        y = fn(jax.tree.map(lambda x: lax.dynamic_index_in_dim(x, i, keepdims=False), xs))
        return jax.tree.map(lambda o, v: lax.dynamic_update_index_in_dim(o, v, i, 0), out, y)

    return jax.tree.map(lambda o: o[:n], lax.fori_loop(0, count, body, out))
