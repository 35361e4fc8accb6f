"""Shared storage for work units that checkpoint themselves (`--storage URI`, backends/ray_backend.py).

`Storage(uri)` opens a directory every node of a cluster can reach (a plain path, or `file:///...`) or any
filesystem URI that `pyarrow.fs` opens (`s3://bucket/prefix`, `gs://bucket/prefix`: the same code, with
credentials from the environment as pyarrow reads them). Files are safetensors (no pickle) holding a content
checksum that every read checks (store/checksums.py). A write is atomic: on a local or shared disk a
temporary file is fsynced and renamed (store/files.write_atomic); on an object store the object appears
whole when its upload completes, or not at all.
"""

from __future__ import annotations

import json
import struct
import uuid
from typing import Any

import numpy as np

from gymlab.errors import ExperimentError, first_line
from gymlab.store import checksums

UNIT_REMEDY = "remove it to start that unit over"


class Storage:
    """Named safetensors files under the root of `uri`; picklable (reopened from its URI where unpickled)."""

    def __init__(self, uri: str):
        uri = str(uri)
        self.uri = uri if "://" in uri else _absolute(uri)  # the same folder from any working directory
        self._open()

    def _open(self) -> None:
        from pyarrow import fs as pafs

        target = self.uri if "://" in self.uri else f"file://{self.uri}"
        try:
            self.fs, self.root = pafs.FileSystem.from_uri(target)
        except Exception as e:  # pyarrow raises ArrowInvalid, ArrowNotImplementedError, OSError, ...
            raise ExperimentError(f"--storage {self.uri!r} cannot be opened ({first_line(e)})") from None
        self.local = isinstance(self.fs, pafs.LocalFileSystem)
        try:
            self.fs.create_dir(self.root, recursive=True)
        except Exception as e:
            raise ExperimentError(f"--storage {self.uri!r}: cannot create {self.root} ({first_line(e)})") from None

    def __getstate__(self) -> dict[str, Any]:
        return {"uri": self.uri}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.uri = state["uri"]
        self._open()

    def path(self, name: str) -> str:
        return f"{self.root.rstrip('/')}/{name}"

    def write(self, name: str, arrays: dict[str, np.ndarray], metadata: dict[str, str]) -> None:
        """Write the arrays (and string metadata) as the file `name`, atomically."""
        from safetensors.numpy import save

        contiguous = {k: np.ascontiguousarray(v) for k, v in arrays.items()}
        data = save(contiguous, metadata=checksums.with_digest(contiguous, metadata))
        path = self.path(name)
        parent = path.rpartition("/")[0]
        self.fs.create_dir(parent, recursive=True)
        if self.local:
            from pathlib import Path

            from gymlab.store import files

            files.write_atomic(Path(path), lambda tmp: tmp.write_bytes(data))
            return
        tmp = f"{parent}/.{name.rpartition('/')[2]}.{uuid.uuid4().hex}.tmp"
        with self.fs.open_output_stream(tmp) as f:
            f.write(data)
        self.fs.move(tmp, path)

    def read(self, name: str) -> tuple[dict[str, np.ndarray], dict[str, str]] | None:
        """The arrays and metadata of the file `name`, or None when there is none; ExperimentError when
        it is damaged (unreadable, or not matching its checksum: store/checksums.py)."""
        from safetensors.numpy import load

        data = self._bytes(name)
        if data is None:
            return None
        try:
            arrays, meta = load(data), _metadata(data)
        except Exception as e:  # safetensors raises several types for a damaged file
            raise ExperimentError(f"cannot read {self.uri}/{name} ({first_line(e)}); {UNIT_REMEDY}") from None
        return arrays, checksums.verify(f"{self.uri}/{name}", arrays, meta, UNIT_REMEDY)

    def _bytes(self, name: str) -> bytes | None:
        try:
            with self.fs.open_input_file(self.path(name)) as f:
                return f.read()
        except FileNotFoundError:
            return None

    def remove_dir(self, name: str) -> None:
        """Remove the folder `name` and everything in it (nothing when it is missing)."""
        from contextlib import suppress

        with suppress(FileNotFoundError):
            self.fs.delete_dir(self.path(name))


def _absolute(path: str) -> str:
    from pathlib import Path

    return str(Path(path).expanduser().resolve())


def _metadata(data: bytes) -> dict[str, str]:
    """The `__metadata__` of a safetensors file's bytes (its header: an 8-byte length, then JSON)."""
    (size,) = struct.unpack("<Q", data[:8])
    return json.loads(data[8:8 + size]).get("__metadata__") or {}
