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

import dataclasses
import math
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from gymlab.configs import algorithms
from gymlab.configs.experiment import ExperimentConfig, compile_group, structure
from gymlab.errors import ExperimentError
from gymlab.store import records as records_mod
from gymlab.store import trees
from gymlab.store.storage import Storage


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


def added_carry_arrays(exp_config: ExperimentConfig) -> set[str]:
    """The carry arrays a checkpoint saved by an older gymlab may lack: its traced fields added since."""
    from gymlab.agents.core.fields import added_traced_fields

    return {f"hp/{name}" for name in added_traced_fields(type(exp_config.agent))}


def check_traced(where: str, flat_carries: dict[str, np.ndarray], hp: dict[str, np.ndarray]) -> None:
    """Refuse (one line) saved carries whose traced values ("hp/<name>", float32 [runs]) are not the runs'
    `hp`: a resume would go on training with other values than its config says. A value the carries lack
    (a traced field added since they were saved: `added_carry_arrays`) is not compared."""
    for name, values in hp.items():
        saved = flat_carries.get(f"hp/{name}")
        values = np.asarray(values, np.float32)
        if saved is not None and (saved.shape != values.shape or saved.tobytes() != values.tobytes()):
            run = int(np.argmax(saved != values)) if saved.shape == values.shape else 0
            raise ExperimentError(f"{where} holds {name} = {float(saved.reshape(-1)[run]):g} for run {run}, the "
                                  f"config {float(values[run]):g}: the config was changed after training began; "
                                  "put it back, or train into another --out")


def with_hp(carries: dict, hp: dict[str, np.ndarray]) -> dict:
    """`carries` with their numeric hyperparameters (`carries["hp"]`) replaced by the per-run `hp`."""
    import jax

    if set(hp) != set(carries.get("hp", {})):
        raise ExperimentError(f"hyperparameters {sorted(hp)} do not match the trainer's "
                              f"{sorted(carries.get('hp', {}))}")
    per_run = next(x for x in jax.tree.leaves(carries) if x.ndim == 1)  # placed as the other [runs] arrays
    if not isinstance(per_run, jax.Array):  # a backend with host (numpy) carries keeps them on the host
        return dict(carries, hp={k: np.asarray(v, np.float32) for k, v in hp.items()})
    return dict(carries, hp={k: jax.device_put(np.asarray(v, np.float32), per_run.sharding) for k, v in hp.items()})


@dataclasses.dataclass(frozen=True)
class UnitJob:
    """A work unit that checkpoints itself: runs `runs` of `exp_config` from `keys` (one per run) with the
    traced values `hp` ({name: [runs]}), trained chunk by chunk, each chunk's carries and records written
    atomically to `storage` as the file `name` (metadata: episodes_done; and, after a short last chunk,
    the carries at the last chunk boundary as "boundary/..." with boundary_done)."""

    exp_config: ExperimentConfig
    runs: range
    keys: np.ndarray
    hp: dict[str, np.ndarray]
    storage: Storage
    name: str


@dataclasses.dataclass
class _UnitState:
    carries: Any
    records: list[dict[str, np.ndarray]]
    done: int


class UnitProgram:
    """Runs units in this process, keeping one compiled batch per compile group (a worker holds one)."""

    def __init__(self):
        self._batches: dict[Any, Any] = {}
        self._units: dict[str, _UnitState] = {}  # the units this process holds, by file name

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

    def step(self, job: UnitJob) -> dict[str, Any]:
        """Advance the unit `job` by one chunk (the short last one at the end; nothing once it is
        complete) and write its file; {"done": its episodes, "seconds", "resumed_from": the episodes read from its file
        when this process took the unit up, else None}. The unit's state stays in this
        process between calls; a process that does not hold it (a restarted worker, another node) resumes
        from the unit's file, so a retried call loses at most that chunk and gives the same bits."""
        start = time.perf_counter()
        state = self._units.get(job.name)
        resumed_from = None
        if state is None:
            state = self._resume(job)
            resumed_from = state.done if state.done else None
        self._units[job.name] = state
        chunk, episodes = job.exp_config.chunk_episodes, job.exp_config.episodes
        if state.done < episodes:
            n = min(chunk, episodes - state.done)
            boundary = trees.flatten(self._host(state.carries)) if n < chunk else None
            state.carries, recs = self.batch(job.exp_config).run_episodes(state.carries, n)
            state.records.append({k: np.asarray(v) for k, v in self._host(recs).items()})
            state.done += n
            self._save(job, state, boundary)
        if state.done >= episodes:
            del self._units[job.name]  # its file holds it all
        return {"done": state.done, "seconds": time.perf_counter() - start, "resumed_from": resumed_from}

    def _resume(self, job: UnitJob) -> _UnitState:
        """The unit's state from its file in storage, or from its keys when it has none yet."""
        carries = self.batch(job.exp_config).init(job.keys)
        if job.hp:
            carries = with_hp(carries, job.hp)
        saved = job.storage.read(job.name)
        if saved is None:
            return _UnitState(carries, [], 0)
        arrays, meta = saved
        flat = trees.prefixed(arrays, "carry/")
        check_traced(f"the unit file {job.storage.uri}/{job.name}", flat, job.hp)
        restored = trees.restore_like(self._host(carries), flat, f"unit file {job.storage.uri}/{job.name}",
                                      added_carry_arrays(job.exp_config))
        recs = trees.prefixed(arrays, "records/")
        return _UnitState(restored, [recs] if recs else [], int(meta["episodes_done"]))

    def _save(self, job: UnitJob, state: _UnitState, boundary: dict[str, np.ndarray] | None) -> None:
        arrays = {f"carry/{k}": v for k, v in trees.flatten(self._host(state.carries)).items()}
        arrays.update({f"records/{k}": v for k, v in records_mod.concat_chunks(state.records).items()})
        meta = {"episodes_done": str(state.done)}
        if boundary is not None:
            arrays.update({f"boundary/{k}": v for k, v in boundary.items()})
            meta["boundary_done"] = str(state.done - (state.done % job.exp_config.chunk_episodes))
        job.storage.write(job.name, arrays, meta)

    @staticmethod
    def _host(tree: Any) -> Any:
        import jax

        return jax.device_get(tree)
