"""The final carries of an experiment's runs, wherever they are: held in memory, or in the work units'
files in shared storage (store/storage.py), read one unit at a time.

The runner's final files (experiments/runner.finish_folder, a sweep's cells) are written from a
`RunSource`: every run's parameters (`take`) and the continuation state (`continuation_parts`, streamed
into one file by store/files.write_array_parts), so a driver never needs every run's carry at once.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import numpy as np

from gymlab.store import trees

Flat = dict[str, np.ndarray]


@dataclasses.dataclass(frozen=True)
class Part:
    """Runs `runs` (indices of the source) whose flattened carries `load()` gives as (carries at the end,
    carries at the continuation boundary or None when that is the end); `specs` {name: (dtype, shape)}."""

    runs: range
    specs: dict[str, tuple[Any, tuple[int, ...]]]
    load: Callable[[], tuple[Flat, Flat | None]]


class RunSource:
    """The carries of runs 0..runs-1 in consecutive parts; `continuation_done` is the episode the
    continuation state is at (the last chunk boundary)."""

    def __init__(self, parts: list[Part], continuation_done: int):
        self.parts, self.continuation_done = parts, continuation_done
        self.runs = sum(len(p.runs) for p in parts)
        self._cached: tuple[int, tuple[Flat, Flat | None]] | None = None

    @classmethod
    def held(cls, carries: Any, boundary: tuple[Flat, int] | None, done: int) -> RunSource:
        """Host carries in memory (any pytree with a leading [runs] axis), with the runner's boundary."""
        flat = trees.flatten(carries)
        runs = len(next(iter(flat.values())))
        specs = {k: (v.dtype, v.shape) for k, v in flat.items()}
        part = Part(range(runs), specs, lambda: (flat, None if boundary is None else boundary[0]))
        return cls([part], done if boundary is None else boundary[1])

    def _load(self, i: int) -> tuple[Flat, Flat | None]:
        if self._cached is None or self._cached[0] != i:
            self._cached = None  # the previous part is released before the next is read
            self._cached = (i, self.parts[i].load())
        return self._cached[1]

    def take(self, runs: range) -> dict[str, Any]:
        """The carries of `runs` (within one part or across parts) as nested dicts of host arrays, named
        as the carry's pytree (trees.nest), e.g. for a trainer's `policy_params`."""
        pieces = []
        for i, part in enumerate(self.parts):
            lo, hi = max(runs.start, part.runs.start), min(runs.stop, part.runs.stop)
            if lo < hi:
                flat = self._load(i)[0]
                pieces.append({k: v[lo - part.runs.start:hi - part.runs.start] for k, v in flat.items()})
        joined = pieces[0] if len(pieces) == 1 else {k: np.concatenate([p[k] for p in pieces]) for k in pieces[0]}
        return trees.nest(joined)

    def sub(self, runs: range) -> RunSource:
        """The runs `runs` of this source as a source of their own (run 0 = runs.start)."""
        parts = []
        for i, part in enumerate(self.parts):
            lo, hi = max(runs.start, part.runs.start), min(runs.stop, part.runs.stop)
            if lo < hi:
                cut = slice(lo - part.runs.start, hi - part.runs.start)
                specs = {k: (d, (hi - lo, *s[1:])) for k, (d, s) in part.specs.items()}
                parts.append(Part(range(lo - runs.start, hi - runs.start), specs,
                                  lambda i=i, cut=cut: _cut(self._load(i), cut)))
        return RunSource(parts, self.continuation_done)

    def continuation_parts(self) -> list[tuple[dict, Callable[[], Flat]]]:
        """(specs, load) of every part's continuation state, for files.write_array_parts."""
        return [(p.specs, lambda i=i: _continuation(self._load(i))) for i, p in enumerate(self.parts)]


def _cut(loaded: tuple[Flat, Flat | None], cut: slice) -> tuple[Flat, Flat | None]:
    end, boundary = loaded
    return {k: v[cut] for k, v in end.items()}, None if boundary is None else {k: v[cut] for k, v in boundary.items()}


def _continuation(loaded: tuple[Flat, Flat | None]) -> Flat:
    end, boundary = loaded
    return end if boundary is None else boundary
