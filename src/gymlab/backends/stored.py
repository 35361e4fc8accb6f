"""Work units that advance on their own and checkpoint themselves (`--backend ray --storage URI`).

Each unit of an experiment (a slice of its runs, units.unit_runs) gets its own Ray actor, which keeps the
unit's carries between chunks and writes, after every chunk, the unit's carries and records to one file
in shared storage (store/storage.py; units.UnitProgram.step). The driver sends each unit's next call as
soon as its last one returns, never waiting for the other units, and holds only their episode counts, so
its memory and I/O do not grow with the runs. An actor whose worker or node dies is restarted by Ray
wherever there is room and resumes from the unit's last file (at most one chunk of that unit is lost).
Ray starts an actor when the cluster has its CPUs free, so the units of several sessions (compile groups
of a sweep, run side by side) share the cluster as it allows. A finished unit's actor is released.

The plan, `DIR/checkpoint/storage.json` (the storage URI, this folder's key in it, the units' run slices),
is written once, so a driver killed with kill -9 and started again with the same command finds every
unit's file. When the plan is made, a checkpoint the folder already has (trained locally, or a
continuation or a halving rung) is split into the units' first files. At the end the driver reads the
units' files one at a time into the folder's usual final files (store/run_source.py).
"""

from __future__ import annotations

import time
import uuid
from pathlib import Path
from typing import Any

import numpy as np

from gymlab.backends import units
from gymlab.configs.experiment import ExperimentConfig
from gymlab.errors import ExperimentError
from gymlab.store import files as _io
from gymlab.store import trees
from gymlab.store.run_source import Part, RunSource
from gymlab.store.storage import Storage

PLAN_FILE = "storage.json"


class ActorLost(Exception):
    """A unit's actor is gone for good (RayBackend.get with lost_ok)."""


class StoredSession:
    """One experiment's units, each in an actor of its own that checkpoints itself to `storage`."""

    stores_units = True

    def __init__(self, pool: Any, exp_config: ExperimentConfig, unit_runs: list[range], storage: Storage):
        self.pool, self.exp_config, self.unit_runs, self.storage = pool, exp_config, unit_runs, storage

    def train(self, out: Path, keys: np.ndarray, hp: dict[str, np.ndarray], seed: Any,
              on_progress: Any) -> tuple[RunSource, dict[str, np.ndarray]]:
        """Every unit to the end (resumed from its file when there is one); (the final carries, the records
        of all runs). `seed` is (flattened carries, records, episodes) of the folder's own checkpoint, or
        None; `on_progress(episodes)` gets the episodes every unit has reached, as it grows."""
        key, unit_runs = self._plan(out, seed)
        self.key = key
        jobs = [units.UnitJob(self.exp_config, r, keys[r.start:r.stop], {k: v[r.start:r.stop] for k, v in hp.items()},
                              self.storage, _unit_file(key, r)) for r in unit_runs]
        self._run(jobs, on_progress)
        return self._gather(jobs)

    def _plan(self, out: Path, seed: Any) -> tuple[str, list[range]]:
        """This folder's key in storage and its units, from the plan file, or made (and the units seeded)."""
        path = out / "checkpoint" / PLAN_FILE
        plan = read_plan(path)
        if plan is not None and plan[0] == self.storage.uri:
            return plan[1], plan[2]
        key = uuid.uuid4().hex
        if seed is not None:
            flat, recs, done = seed
            for r in self.unit_runs:
                arrays = {f"carry/{k}": v[r.start:r.stop] for k, v in flat.items()}
                arrays.update({f"records/{k}": v[r.start:r.stop] for k, v in recs.items()})
                self.storage.write(_unit_file(key, r), arrays, {"episodes_done": str(done)})
        path.parent.mkdir(exist_ok=True)
        _io.write_json(path, {"uri": self.storage.uri, "key": key,
                              "units": [[r.start, r.stop] for r in self.unit_runs]})
        return key, self.unit_runs

    def _run(self, jobs: list[units.UnitJob], on_progress: Any) -> None:
        """Each unit's calls one after another in its own actor, all units at once. A unit whose actor Ray
        gives up on (its node lost, or restarts used up) gets a new actor, wherever Ray places it, which
        resumes from the unit's file; max_retries times per unit."""
        ray, episodes = self.pool.ray, self.exp_config.episodes
        cpu_start = time.process_time()
        actors = [self.pool.new_actor() for _ in jobs]
        job_refs = [ray.put(job) for job in jobs]
        refs = {actors[u].step.remote(job_refs[u]): u for u in range(len(jobs))}
        done, lost = [0] * len(jobs), [0] * len(jobs)
        try:
            while refs:
                ready, _ = ray.wait(list(refs), num_returns=1)
                u = refs.pop(ready[0])
                try:
                    reply = self.pool.get(ready[0], lost_ok=lost[u] < self.pool.max_retries)
                except ActorLost:
                    lost[u] += 1
                    self.pool.release(actors[u])
                    actors[u] = self.pool.new_actor()
                    refs[actors[u].step.remote(job_refs[u])] = u
                    continue
                self.pool.unit_log.append((jobs[u].name, reply))
                done[u] = reply["done"]
                if done[u] < episodes:
                    refs[actors[u].step.remote(job_refs[u])] = u
                else:
                    self.pool.release(actors[u])
                on_progress(min(done))
        finally:
            for actor in actors:
                self.pool.release(actor)
            self.pool.scheduling_cpu_s += time.process_time() - cpu_start

    def _gather(self, jobs: list[units.UnitJob]) -> tuple[RunSource, dict[str, np.ndarray]]:
        """The final carries (read again unit by unit when the folder's files are written) and all records."""
        parts, records = [], []
        boundary_done = None
        for job in jobs:
            arrays, meta = self._read(job)
            records.append(trees.prefixed(arrays, "records/"))
            specs = {k: (v.dtype, v.shape) for k, v in trees.prefixed(arrays, "carry/").items()}
            boundary_done = int(meta.get("boundary_done", meta["episodes_done"]))
            parts.append(Part(job.runs, specs, lambda job=job: _split(self._read(job)[0])))
            del arrays
        joined = {k: np.concatenate([r[k] for r in records]) for k in records[0]}
        if next(iter(joined.values())).shape[1] != self.exp_config.episodes:
            raise ExperimentError(f"the units' files in {self.storage.uri} do not hold every episode")
        return RunSource(parts, boundary_done), joined

    def _read(self, job: units.UnitJob) -> tuple[dict[str, np.ndarray], dict[str, str]]:
        saved = self.storage.read(job.name)
        if saved is None:
            raise ExperimentError(f"the unit file {self.storage.uri}/{job.name} is missing")
        return saved

    def cleanup(self) -> None:
        """Remove the trained folder's unit files from storage (once its final files are written)."""
        self.storage.remove_dir(self.key)


def read_plan(path: Path) -> tuple[str, str, list[range]] | None:
    """(URI, key, units) of a folder's storage plan, None when it has none; a one-line ExperimentError
    when it is damaged."""
    if not path.is_file():
        return None
    plan = _io.read_json_object(path, "storage plan")
    try:
        units_ = [range(int(a), int(b)) for a, b in plan["units"]]
        return str(plan["uri"]), str(plan["key"]), units_
    except (KeyError, TypeError, ValueError):
        raise ExperimentError(f"{path} is not a storage plan (uri, key, units); remove it to start the "
                              "units over") from None


def _unit_file(key: str, runs: range) -> str:
    """The storage name of the unit of runs `runs` of the folder whose key is `key`."""
    return f"{key}/runs-{runs.start}-{runs.stop}.safetensors"


def _split(arrays: dict[str, np.ndarray]) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray] | None]:
    """(carries, boundary carries or None) of a unit file's arrays."""
    return trees.prefixed(arrays, "carry/"), trees.prefixed(arrays, "boundary/") or None

