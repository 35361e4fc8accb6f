"""Continuing a finished experiment to a larger `episodes`, bit-identical to that budget from the start.

A complete folder keeps `continuation.safetensors`: every run's carry at episode A, the last chunk
boundary (A = episodes rounded down to a multiple of chunk_episodes). Bits depend on the chunk
sequence, since each chunk length is its own compiled program; a run with the larger budget has its
boundaries at every multiple of chunk_episodes, so continuing from A (recomputing the short last chunk,
if there was one, as part of a full chunk) follows exactly its chunk sequence.

Starting a continuation turns the folder back into an ordinary partial one: a checkpoint is made from
the carries and the first A episodes of records.parquet, then metadata.json says "running", then
config.yaml gets the new budget; a kill at any point leaves a folder that the same command resumes.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from gymlab.errors import ExperimentError
from gymlab.store import files as _io

FILE = "continuation.safetensors"


def save(out: Path, parts: list, episodes_done: int) -> None:
    """Write the carries at episode `episodes_done` (flattened "a/b" names, leading [runs] axis), given as
    parts of consecutive runs (files.write_array_parts: one part in memory at a time)."""
    _io.write_array_parts(out / FILE, parts, metadata={"episodes_done": str(episodes_done)})


def check_extension(out: Path, saved: dict[str, Any], new: dict[str, Any], differ: list[str]) -> bool:
    """Whether `new` continues the experiment `saved` of folder `out` (only a larger `episodes`)."""
    if differ != ["episodes"]:
        return False
    if new["episodes"] < saved["episodes"]:
        raise ExperimentError(f"{out} holds {saved['episodes']} episodes per run; an experiment can be "
                              f"continued to more episodes, not fewer; choose another --out")
    return True


def load(out: Path, runs: int) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray], int, dict[str, Any]]:
    """(flattened carries at episode A, the records of episodes < A as [runs, A] arrays, A, metadata.json)
    of the complete folder `out`; ExperimentError if it cannot be continued."""
    from gymlab.store import results

    file = out / FILE
    if not file.is_file():
        raise ExperimentError(f"{out} was finished without {FILE} (made by an older gymlab), so it cannot be "
                              f"continued; train the larger budget into another --out")
    carries, done = _read(file)
    frame = results.load_records(out)
    kept = frame[frame["episode"] < done].sort_values(["run", "episode"], kind="stable")
    if len(kept) != runs * done:
        raise ExperimentError(f"{out}/records.parquet does not hold {done} episodes of {runs} runs")
    records = {c: kept[c].to_numpy().reshape(runs, done) for c in kept.columns if c not in ("run", "episode")}
    metadata = _io.read_json_object(out / "metadata.json", "metadata file")
    return carries, records, done, metadata


def check(out: Path) -> None:
    """Refuse (one line) the folder `out`'s continuation state if it is damaged or does not match its
    checksum; nothing when the folder has none."""
    if (out / FILE).is_file():
        _read(out / FILE)


def _read(file: Path) -> tuple[dict[str, np.ndarray], int]:
    """(flattened carries, the episode they are at) of a continuation file, checked."""
    try:
        carries, meta = _io.read_arrays(file, remedy="remove it (the folder's results stay, but cannot be "
                                        "continued) or train into another --out")
        return carries, int(meta["episodes_done"])
    except ExperimentError:
        raise
    except Exception as e:  # safetensors raises several types for a damaged file
        raise ExperimentError(f"cannot read {file} ({type(e).__name__}); train into another --out") from None


def mark_running(out: Path, new_config: dict[str, Any], metadata: dict[str, Any], done: int) -> None:
    """After the checkpoint is written: metadata.json "running", then config.yaml with the new budget."""
    _io.write_json(out / "metadata.json", metadata | {"status": "running", "episodes_done": done,
                                                      "episodes": new_config["episodes"]})
    _io.write_yaml(out / "config.yaml", new_config)
