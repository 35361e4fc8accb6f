"""Per-episode records: the trainer's `[runs, episodes]` arrays as the long table saved to Parquet."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gymlab.record_schema import COLUMNS  # records.parquet's column order, the one schema agents/ shares


def concat_chunks(chunks: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """Chunks of `[runs, n]` record arrays joined along the episode axis."""
    if not chunks:
        return {}
    return {k: np.concatenate([c[k] for c in chunks], axis=1) for k in chunks[0]}


def columns(records: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """One flat array per column, rows (run, episode) both counted from 0, sorted by run then episode."""
    runs, episodes = next(iter(records.values())).shape
    flat = {
        "run": np.repeat(np.arange(runs, dtype=np.int32), episodes),
        "episode": np.tile(np.arange(episodes, dtype=np.int32), runs),
    }
    ordered = [k for k in COLUMNS if k in records] + sorted(k for k in records if k not in COLUMNS)
    for key in ordered:
        flat[key] = np.asarray(records[key]).reshape(-1)
    return flat


def write_parquet(path: Path, records: dict[str, np.ndarray]) -> None:
    """records.parquet, atomically, with pyarrow alone, its columns' checksum in the schema metadata
    (store/checksums.py); reads back with `read_table` (or `pd.read_parquet`) as the DataFrame of
    `columns`. Arrays are built from their buffers: `pa.array` would import pandas (~0.4 s of a small
    experiment's start-up) to check what kind of object it was given."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from gymlab.store import checksums
    from gymlab.store import files as _io

    flat = columns(records)
    names, arrays = zip(*((name, _arrow_array(pa, v)) for name, v in flat.items()))
    table = pa.Table.from_arrays(list(arrays), names=list(names),
                                 metadata={checksums.KEY: checksums.digest(flat)})
    _io.write_atomic(Path(path), lambda tmp: pq.write_table(table, tmp))


def read_table(path: Path, remedy: str):
    """A Parquet file gymlab wrote (records.parquet, sweep.parquet) as a pyarrow Table, its columns checked
    against the checksum in its schema metadata (a mismatch: one-line ExperimentError naming the file and
    saying `remedy`); pyarrow's own errors for a file it cannot parse pass through."""
    import pyarrow.parquet as pq

    from gymlab.store import checksums

    table = pq.read_table(path)
    meta = {k.decode(): v.decode() for k, v in (table.schema.metadata or {}).items()}
    checksums.verify(path, checksums.table_arrays(table), meta, remedy)
    return table


def write_frame(path: Path, frame) -> None:
    """A pandas DataFrame as a Parquet file (no index), atomically, with its columns' checksum in the
    schema metadata as `write_parquet` writes it; reads back with `read_table(path).to_pandas()`."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from gymlab.store import checksums
    from gymlab.store import files as _io

    table = pa.Table.from_pandas(frame, preserve_index=False)
    table = table.replace_schema_metadata({**(table.schema.metadata or {}),
                                           checksums.KEY: checksums.digest(checksums.table_arrays(table))})
    _io.write_atomic(Path(path), lambda tmp: pq.write_table(table, tmp))


def _arrow_array(pa, values: np.ndarray):
    """A pyarrow array of the 1-D numeric or bool numpy array `values` (no nulls)."""
    values = np.ascontiguousarray(values)
    if values.dtype == np.bool_:  # arrow packs bools into bits, least significant first
        return pa.Array.from_buffers(pa.bool_(), len(values),
                                     [None, pa.py_buffer(np.packbits(values, bitorder="little"))])
    return pa.Array.from_buffers(pa.from_numpy_dtype(values.dtype), len(values), [None, pa.py_buffer(values)])
