"""The per-episode records: what every trainer writes for each episode and records.parquet holds.

One definition for the two packages that cannot import each other: `agents/` fills buffers of these
dtypes (`agents/core/records.py`), `store/` writes and checks these columns (`store/records.py`). It
imports nothing, so every package may use it (docs/architecture.md).
"""

# Every trainer's records, name: dtype (numpy's dtype names, which JAX takes alike). An algorithm adds
# its own float32 records as extras (DQN's epsilon; PPO's entropy, approx_kl, clip_frac).
RECORD_DTYPES = {
    "length": "int32",
    "return": "float32",
    "cum_steps": "int32",
    "loss": "float32",
    "value_mean": "float32",
    "finite": "bool",
}
INDEX = ("run", "episode")  # int32 columns the store adds, both counted from 0
# records.parquet's column order: the index, every trainer's records, DQN's epsilon; other extras last, sorted
COLUMNS = (*INDEX, *RECORD_DTYPES, "epsilon")
REQUIRED = (*INDEX, *RECORD_DTYPES)  # the columns every records.parquet has
