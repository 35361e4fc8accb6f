"""Pieces every algorithm shares: the finiteness check and the per-episode records buffer (its keys and
dtypes: `gymlab.record_schema.RECORD_DTYPES`)."""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp

from gymlab.record_schema import RECORD_DTYPES


def all_finite(tree: Any) -> jax.Array:
    """True when every leaf of `tree` is finite (a scalar bool array)."""
    leaves = [jnp.all(jnp.isfinite(x)) for x in jax.tree.leaves(tree) if jnp.issubdtype(x.dtype, jnp.inexact)]
    return jnp.all(jnp.stack(leaves)) if leaves else jnp.array(True)


def empty_records(n: int, extra: tuple[str, ...] = ()) -> dict[str, jax.Array]:
    """A length-`n` buffer for the per-episode records (`extra` float32 keys, e.g. "epsilon")."""
    dtypes = RECORD_DTYPES | {k: "float32" for k in extra}
    return {k: jnp.zeros((n,), d) for k, d in dtypes.items()}


def write_record(records: dict, index: jax.Array, row: dict, when: jax.Array | bool = True) -> dict:
    """`records` with entry `index` set to `row` (same keys) where `when` holds (always: no read of the old entry)."""
    out = {}
    for k, buf in records.items():
        value = jnp.asarray(row[k], buf.dtype)
        if when is not True:
            value = jnp.where(when, value, buf[index])
        out[k] = buf.at[index].set(value, mode="drop")
    return out


def safe_mean(total: jax.Array, count: jax.Array) -> jax.Array:
    """total / count, NaN where count is 0."""
    return jnp.where(count > 0, total / jnp.maximum(count, 1), jnp.nan).astype(jnp.float32)
