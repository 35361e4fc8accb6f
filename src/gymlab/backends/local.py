"""The local backend: every run of an experiment in this process, one program over all host devices.

`open_backend(name)` gives it or, for "ray", `ray_backend.RayBackend` (imported only then).
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Any

from gymlab.configs import algorithms
from gymlab.configs.experiment import ExperimentConfig, compile_group
from gymlab.errors import ExperimentError

BACKENDS = ("local", "ray")


class LocalBackend:
    """Every run in this process, one program over all host devices (the runner as it always was).

    With `block_runs` (a sweep's successive halving: the last rung's runs), experiments of more runs train
    a block at a time, and experiments of one compile group share one batch, and so its compiled programs:
    each rung of a search continues its survivors without tracing or compiling again.
    """

    name = "local"

    def __init__(self, block_runs: int | None = None):
        self.block_runs = block_runs
        self._batches: dict[Any, Any] = {}

    def session(self, exp_config: ExperimentConfig, trainer: Any) -> _LocalSession:
        if self.block_runs is None or algorithms.is_host_loop(trainer):
            return _LocalSession(exp_config, algorithms.batched(trainer))
        key = compile_group(exp_config)
        if key not in self._batches:
            self._batches[key] = algorithms.batched(trainer, block_runs=self.block_runs)
        return _LocalSession(exp_config, self._batches[key])

    def close(self) -> None:
        """Nothing to release."""


class _LocalSession:
    def __init__(self, exp_config: ExperimentConfig, batch: Any):
        self.exp_config, self.batch = exp_config, batch

    def init(self, keys: Any) -> Any:
        return self.batch.init(keys)

    def advance(self, carries: Any, n: int) -> tuple[Any, dict]:
        return self.batch.run_episodes(carries, n)


@contextlib.contextmanager
def open_backend(name: str = "local", address: str | None = None, num_cpus_per_unit: int = 1,
                 quiet: bool = False, storage: str | None = None, **ray_options: Any) -> Iterator[Any]:
    """The backend `name` ("local" or "ray"), closed on exit (a Ray backend also on Ctrl-C or error).

    `address` (else RAY_ADDRESS) joins a running Ray cluster; without one a local Ray instance is started.
    `storage` (a URI) makes Ray's work units checkpoint themselves there (backends/stored.py).
    """
    if name not in BACKENDS:
        raise ExperimentError(f"unknown backend {name!r}; known: {', '.join(BACKENDS)}")
    if name == "local":
        for flag, value in (("--address", address), ("--storage", storage)):
            if value is not None:
                raise ExperimentError(f"{flag} needs --backend ray")
        yield LocalBackend()
        return
    from gymlab.backends import ray_backend

    chosen = ray_backend.RayBackend(address=address, num_cpus_per_unit=num_cpus_per_unit, quiet=quiet,
                                    storage=storage, **ray_options)
    try:
        yield chosen
    finally:
        chosen.close()
