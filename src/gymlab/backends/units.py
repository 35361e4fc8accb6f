"""Backends and work units: where the runs of an experiment are trained, chunk after chunk.

A work unit is (compile group x runs): the compile group (algo, env, agent config) fixes the compiled
program, the runs are run indices of the experiment, run i starting from `run_key(seed, i)`. A unit
advances its runs by one chunk of episodes and hands back their carries and records; since runs are
independent and a run's bits depend on (seed, i) and the chunking only, any split of the runs into
units gives the local runner's bits on the same device layout (REINFORCE's runs are vmapped in
groups of `VMAP_GROUP`, so units hold whole groups). A sweep's compile group is one experiment whose
runs are its cells' runs (given keys and per-run hyperparameters); its units hold whole cells.

The runner asks a backend for a session per experiment: `session.init(keys)` gives the carries of all
runs from their keys (`run_key(seed, i)`, or a sweep's), `session.advance(carries, n)` the next n
episodes of every run (carries, records with a leading [runs] axis). `local.LocalBackend` is one unit
of all runs in this process, no Ray; `ray_backend.RayBackend` spreads units over Ray workers. See
docs/architecture.md (backends).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from gymlab.configs import algorithms
from gymlab.configs.experiment import ExperimentConfig, compile_group, structure


def granule(batch_mode: str, devices: int) -> int:
    """The fewest runs a unit should hold: whole vmap groups on every device, or one run per device."""
    from gymlab.agents.core.batch import VMAP_GROUP

    return devices * (VMAP_GROUP if batch_mode == "vmap" else 1)


def split_runs(runs: int, units: int, size: int) -> list[range]:
    """Runs 0..runs-1 in at most `units` contiguous slices of whole `size`-run granules, as even as can be."""
    granules = -(-runs // size)
    units = max(1, min(units, granules))
    bounds = [min(runs, size * (granules * u // units)) for u in range(units + 1)]
    return [range(a, b) for a, b in zip(bounds, bounds[1:]) if b > a]


def unit_runs(exp_config: ExperimentConfig, batch_mode: str, devices: int, units: int) -> list[range]:
    """The runs of `exp_config` split into at most `units` work units of whole granules; a sweep's
    compile group (a config with `cells`) in units of whole cells too, unless that leaves fewer units."""
    size = granule(batch_mode, devices)
    plain = split_runs(exp_config.runs, units, size)
    cells = len(exp_config.cells)
    if cells:
        whole = math.lcm(size, exp_config.runs // cells)
        by_cells = split_runs(exp_config.runs, units, whole)
        if len(by_cells) >= len(plain):
            return by_cells
    return plain


def take_runs(tree: Any, runs: range) -> Any:
    """The slice `runs` of every leaf of a host (numpy) pytree with a leading [runs] axis."""
    import jax

    return jax.tree.map(lambda x: np.asarray(x)[runs.start:runs.stop], tree)


def join_runs(trees: Sequence[Any]) -> Any:
    """Host pytrees of consecutive run slices concatenated back along the [runs] axis."""
    import jax

    return jax.tree.map(lambda *xs: np.concatenate(xs), *trees)


def make_trainer(exp_config: ExperimentConfig) -> Any:
    """The trainer of `exp_config`'s compile group: its agent with every traced field at the Config default
    (the runs' values arrive in their carries: `run_hp`), so its programs are the same for any values.
    Builds no program: that happens on first use."""
    algo = algorithms.get_algo(exp_config.algo)
    return algo.make_trainer(structure(exp_config.agent), exp_config.env)


def run_hp(exp_config: ExperimentConfig, trainer: Any) -> dict[str, np.ndarray]:
    """Every run's traced values, {name: float32 [runs]}: the config's for all runs, or for a sweep's
    compile group (`hp` per cell) each cell's for its runs; {} for a trainer without traced values."""
    if not hasattr(trainer, "hp_values") or not exp_config.traced_fields:
        return {}
    if exp_config.hp is not None:
        per_run = exp_config.runs // len(exp_config.cells)
        return {k: np.repeat(np.asarray(v, np.float32), per_run) for k, v in exp_config.hp.items()}
    one = trainer.hp_values(exp_config.agent)
    return {k: np.full(exp_config.runs, v, np.float32) for k, v in one.items()}


class UnitProgram:
    """Runs units in this process, keeping one compiled batch per compile group (a worker holds one)."""

    def __init__(self):
        self._batches: dict[Any, Any] = {}

    def batch(self, exp_config: ExperimentConfig) -> Any:
        key = compile_group(exp_config)
        if key not in self._batches:
            self._batches[key] = algorithms.batched(make_trainer(exp_config))
        return self._batches[key]

    def init(self, exp_config: ExperimentConfig, keys: np.ndarray) -> Any:
        """Host carries of the runs that start from the keys `keys` (one per run)."""
        import jax

        return jax.device_get(self.batch(exp_config).init(keys))

    def advance(self, exp_config: ExperimentConfig, carries: Any, n: int) -> tuple[Any, dict[str, np.ndarray]]:
        """The next `n` episodes of the runs whose host carries are `carries`: host (carries, records)."""
        import jax

        return jax.device_get(self.batch(exp_config).run_episodes(carries, n))
