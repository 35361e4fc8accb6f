"""Per-episode records: the trainer's `[runs, episodes]` arrays as the long DataFrame saved to Parquet."""

from __future__ import annotations

import numpy as np
import pandas as pd

# Column order of records.parquet (docs/architecture.md); `epsilon` only for DQN, unknown extras last.
COLUMNS = ("run", "episode", "length", "return", "cum_steps", "loss", "value_mean", "finite", "epsilon")
REQUIRED = ("run", "episode", "length", "return", "cum_steps", "loss", "value_mean", "finite")


def concat_chunks(chunks: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """Chunks of `[runs, n]` record arrays joined along the episode axis."""
    if not chunks:
        return {}
    return {k: np.concatenate([c[k] for c in chunks], axis=1) for k in chunks[0]}


def to_frame(records: dict[str, np.ndarray]) -> pd.DataFrame:
    """One row per (run, episode), both counted from 0, sorted by run then episode."""
    runs, episodes = next(iter(records.values())).shape
    columns = {
        "run": np.repeat(np.arange(runs, dtype=np.int32), episodes),
        "episode": np.tile(np.arange(episodes, dtype=np.int32), runs),
    }
    ordered = [k for k in COLUMNS if k in records] + sorted(k for k in records if k not in COLUMNS)
    for key in ordered:
        columns[key] = np.asarray(records[key]).reshape(-1)
    return pd.DataFrame(columns)
