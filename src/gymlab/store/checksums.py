"""Content checksums of the array files gymlab writes, checked on every read.

Every safetensors file (params, checkpoints, continuation state, unit files in shared storage) holds
`content_sha256` in its `__metadata__`, and records.parquet holds it in its schema metadata. It is the
SHA-256 of one line per array, names sorted: "<name>\\t<numpy dtype>\\t<shape, comma-separated>\\t<SHA-256 of
the array's C-order bytes>\\n" (for a Parquet file, one array per column: `table_arrays`). Per-array digests let a file
written part by part (files.write_array_parts) be summed as it is written. A file without the entry
(written by an older gymlab) is read unchecked; one whose entry does not match is refused.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from gymlab.errors import ExperimentError

KEY = "content_sha256"
PLACEHOLDER = "0" * 64  # as long as a digest, so that a streamed file's header can be patched in place


class Summer:
    """A checksum built array by array, each array's bytes given in one or more consecutive pieces."""

    def __init__(self) -> None:
        self._arrays: dict[str, tuple[str, tuple[int, ...], Any]] = {}

    def declare(self, name: str, dtype: Any, shape: tuple[int, ...]) -> None:
        self._arrays[name] = (np.dtype(dtype).name, tuple(int(n) for n in shape), hashlib.sha256())

    def update(self, name: str, values: np.ndarray) -> None:
        self._arrays[name][2].update(np.ascontiguousarray(values).view(np.uint8).reshape(-1).data)

    def hexdigest(self) -> str:
        lines = "".join(f"{name}\t{dtype}\t{','.join(map(str, shape))}\t{digest.hexdigest()}\n"
                        for name, (dtype, shape, digest) in sorted(self._arrays.items()))
        return hashlib.sha256(lines.encode()).hexdigest()


def digest(arrays: Mapping[str, np.ndarray]) -> str:
    """The content checksum of named arrays (module docstring)."""
    summer = Summer()
    for name, array in arrays.items():
        array = np.asarray(array)
        summer.declare(name, array.dtype, array.shape)
        summer.update(name, array)
    return summer.hexdigest()


def with_digest(arrays: Mapping[str, np.ndarray], metadata: Mapping[str, str] | None) -> dict[str, str]:
    """`metadata` with the arrays' checksum added."""
    return {**(metadata or {}), KEY: digest(arrays)}


def verify(where: str | Path, arrays: Mapping[str, np.ndarray], metadata: Mapping[str, str], remedy: str
           ) -> dict[str, str]:
    """`metadata` without the checksum, once the arrays match it; arrays that do not are refused (a one-line
    ExperimentError naming `where` and saying `remedy`), those of a file without one taken as they are."""
    saved = metadata.get(KEY)
    if saved is not None and saved != digest(arrays):
        raise ExperimentError(f"{where} is damaged: its contents do not match the checksum written with it; "
                              f"{remedy}")
    return {k: v for k, v in metadata.items() if k != KEY}


def table_arrays(table: Any) -> dict[str, np.ndarray]:
    """The arrays a pyarrow Table's checksum covers: a numeric or bool column without nulls as its numpy
    array (records.parquet's every column), any other column (text, nulls) as the UTF-8 bytes of its
    values written as JSON."""
    import pyarrow as pa

    arrays = {}
    for name in table.column_names:
        column = table.column(name)
        kind = column.type
        if column.null_count == 0 and (pa.types.is_integer(kind) or pa.types.is_floating(kind)
                                       or pa.types.is_boolean(kind)):
            arrays[name] = column.to_numpy()
        else:
            arrays[name] = np.frombuffer(json.dumps(column.to_pylist()).encode(), np.uint8)
    return arrays
