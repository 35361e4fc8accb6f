"""Atomic file writes (temporary file in the same folder, fsync, then os.replace) and safe array files.

A reader, or a run killed at any instant, sees either the old file or the new one, never half of one.
Arrays go to safetensors: no pickle anywhere.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from gymlab.errors import ExperimentError
from gymlab.store import checksums

TMP_SUFFIX = ".tmp"


def write_atomic(path: Path, write: Callable[[Path], None]) -> None:
    """Call `write(tmp)` to produce the file at a temporary path, then move it onto `path`."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}{TMP_SUFFIX}")
    try:
        write(tmp)
        os.chmod(tmp, 0o666 & ~_umask())  # some writers create 0600 files
        with open(tmp, "rb") as f:
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    _fsync_dir(path.parent)


def _umask() -> int:
    """The process's umask (read by setting and restoring it)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _fsync_dir(folder: Path) -> None:
    """Make a rename inside `folder` durable (best effort: not every platform allows it)."""
    with contextlib.suppress(OSError):
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def write_text(path: Path, text: str) -> None:
    """Atomically write `text` (UTF-8)."""
    write_atomic(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def write_json(path: Path, obj: Any) -> None:
    """Atomically write `obj` as indented JSON (NaN and infinities become null)."""
    write_text(path, json.dumps(json_safe(obj), indent=2, sort_keys=False) + "\n")


def write_yaml(path: Path, obj: Any) -> None:
    """Atomically write `obj` as block-style YAML, keys in the given order."""
    write_text(path, dump_yaml(obj))


def dump_yaml(obj: Any) -> str:
    """`obj` as block-style YAML with keys in insertion order."""
    return yaml.safe_dump(obj, sort_keys=False, default_flow_style=False)


def write_arrays(path: Path, arrays: dict[str, np.ndarray], metadata: dict[str, str] | None = None) -> None:
    """Atomically write named numpy arrays (and string metadata) as a safetensors file whose bytes depend
    on its arrays and metadata alone: written by `write_array_parts` (safetensors' own writer orders the
    metadata's keys by a hash seeded anew in every process, so the same file came out with other bytes)."""
    contiguous = {name: np.ascontiguousarray(a) for name, a in arrays.items()}
    specs = {name: (a.dtype, a.shape) for name, a in contiguous.items()}
    write_array_parts(path, [(specs, lambda: contiguous)], metadata)


# safetensors' dtype names (its file format: an 8-byte header length, a JSON header, then the data)
_SAFETENSORS_DTYPES = {"float64": "F64", "float32": "F32", "float16": "F16", "int64": "I64", "int32": "I32",
                       "int16": "I16", "int8": "I8", "uint64": "U64", "uint32": "U32", "uint16": "U16",
                       "uint8": "U8", "bool": "BOOL"}


def write_array_parts(path: Path, parts: list[tuple[dict[str, tuple[Any, tuple[int, ...]]], Callable[[], dict]]],
                      metadata: dict[str, str] | None = None) -> None:
    """Atomically write one safetensors file whose every array is the concatenation, along axis 0, of the
    same-named arrays of `parts`, holding one part in memory at a time. A part is ({name: (dtype,
    shape)}, load), load() giving its arrays; the file reads back as `write_arrays` of the concatenation
    (its checksum summed as the parts are written, then put in the header's placeholder)."""
    names = sorted(parts[0][0])
    if any(sorted(specs) != names for specs, _ in parts):
        raise ValueError("the parts hold different arrays")
    header: dict[str, Any] = {}
    starts: dict[str, list[int]] = {}
    summer = checksums.Summer()
    offset = 0
    for name in names:
        dtype = np.dtype(parts[0][0][name][0])
        shapes = [tuple(specs[name][1]) for specs, _ in parts]
        if not shapes[0]:  # a scalar: nothing to concatenate, so one part only
            if len(parts) > 1:
                raise ValueError(f"{name!r} is a scalar in several parts")
            starts[name], full = [offset], ()
        else:
            row = dtype.itemsize * int(np.prod(shapes[0][1:], dtype=np.int64))
            starts[name], total = [], 0
            for shape in shapes:
                starts[name].append(offset + total * row)
                total += shape[0]
            full = (total, *shapes[0][1:])
        size = dtype.itemsize * int(np.prod(full, dtype=np.int64))
        summer.declare(name, dtype, full)
        header[name] = {"dtype": _SAFETENSORS_DTYPES[dtype.name], "shape": list(full),
                        "data_offsets": [offset, offset + size]}
        offset += size
    header["__metadata__"] = {**(metadata or {}), checksums.KEY: checksums.PLACEHOLDER}
    encoded = json.dumps(header, separators=(",", ":")).encode()
    encoded += b" " * (-len(encoded) % 8)  # the data starts 8-byte aligned, as safetensors writes it
    base = 8 + len(encoded)
    slot = 8 + encoded.index(f'"{checksums.KEY}":"{checksums.PLACEHOLDER}"'.encode()) + len(checksums.KEY) + 4

    def write(tmp: Path) -> None:
        with open(tmp, "wb") as f:
            f.write(len(encoded).to_bytes(8, "little") + encoded)
            f.truncate(base + offset)
            for i, (specs, load) in enumerate(parts):
                arrays = load()
                for name in names:
                    values = np.ascontiguousarray(arrays[name], dtype=header_dtype(header[name]))
                    summer.update(name, values)
                    f.seek(base + starts[name][i])
                    f.write(values.tobytes())
            f.seek(slot)
            f.write(summer.hexdigest().encode())

    write_atomic(path, write)


def header_dtype(entry: dict[str, Any]) -> np.dtype:
    """The numpy dtype of a safetensors header entry."""
    return np.dtype(next(k for k, v in _SAFETENSORS_DTYPES.items() if v == entry["dtype"]))


def read_arrays(path: Path, remedy: str = "remove it") -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """The arrays and string metadata of a safetensors file, checked against its checksum (store/checksums.py:
    a mismatch is a one-line ExperimentError that names the file and says `remedy`); safetensors' own
    errors for a file it cannot parse pass through."""
    from safetensors import safe_open

    arrays = {}
    with safe_open(str(path), framework="numpy") as f:
        meta = f.metadata() or {}
        for name in f.keys():
            arrays[name] = f.get_tensor(name)
    return arrays, checksums.verify(path, arrays, meta, remedy)


def read_json(path: Path, what: str) -> Any:
    """The JSON in `path`; ExperimentError (one line naming the file and `what` it should be) when it is
    missing or unreadable."""
    try:
        return json.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ExperimentError(f"{path}: no such {what}") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ExperimentError(f"{path}: not a readable {what} ({type(exc).__name__})") from None


def read_json_object(path: Path, what: str) -> dict[str, Any]:
    """`read_json` of a file that must hold a JSON object; ExperimentError (one line) if it does not."""
    data = read_json(path, what)
    if not isinstance(data, dict):
        raise ExperimentError(f"{path}: not a {what} (a JSON object)")
    return data


def json_safe(obj: Any) -> Any:
    """Plain JSON types: numpy scalars unwrapped, arrays and Series as lists, non-finite floats as None."""
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray) or type(obj).__name__ == "Series":  # pandas not imported for this
        return [json_safe(v) for v in list(obj)]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    return obj


@contextlib.contextmanager
def deferred_sigint() -> Iterator[None]:
    """Hold back Ctrl-C while the block runs (so a save completes), then deliver it."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    received = []
    previous = signal.signal(signal.SIGINT, lambda *_: received.append(True))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        if received:
            raise KeyboardInterrupt


def load_yaml_config(path: str | Path) -> dict[str, Any]:
    """The mapping in a YAML config file; ExperimentError if it is missing, malformed or not a mapping."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ExperimentError(f"config file not found: {path}") from None
    except OSError as e:
        raise ExperimentError(f"cannot read config file {path}: {e.strerror}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(e, "problem", None) or str(e).splitlines()[0]
        raise ExperimentError(f"malformed YAML in {path}{where}: {problem}") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ExperimentError(f"config file {path} must hold a mapping of keys to values")
    return data


def not_a_folder(path: Path, what: str = "folder") -> ExperimentError:
    """The one-line refusal to write into `path`, which exists and is not a `what`."""
    return ExperimentError(f"{path} exists and is not a {what}; refusing to write into it")


def output_folder(path: str | os.PathLike) -> Path:
    """`path` as a folder to write into (it may not exist yet); ExperimentError where it, or the nearest
    of its parents that exists, is a file."""
    path = Path(path)
    existing = next((p for p in (path, *path.parents) if p.exists()), None)
    if existing is not None and not existing.is_dir():
        raise not_a_folder(existing)
    return path
