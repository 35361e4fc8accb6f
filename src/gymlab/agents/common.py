"""Pieces both agents share: documented config fields, validation, the per-episode records buffer."""

from __future__ import annotations

import dataclasses
from typing import Any

import jax
import jax.numpy as jnp


def hp(default: Any, help: str) -> Any:
    """A config field with a default and the one-line `help` the CLI shows."""
    if isinstance(default, (list, dict, set)):
        raise TypeError("config defaults must be immutable (use a tuple)")
    return dataclasses.field(default=default, metadata={"help": help})


def require(ok: bool, message: str) -> None:
    """Raise ValueError(message) unless `ok`; the message names the offending field."""
    if not ok:
        raise ValueError(message)


def check_positive(name: str, value: float) -> None:
    """`name` must be > 0."""
    require(value > 0, f"{name} must be > 0, got {value!r}")


def check_unit(name: str, value: float) -> None:
    """`name` must lie in [0, 1]."""
    require(0.0 <= value <= 1.0, f"{name} must be in [0, 1], got {value!r}")


def check_choice(name: str, value: str, choices: tuple[str, ...]) -> None:
    """`name` must be one of `choices`."""
    require(value in choices, f"{name} must be one of {', '.join(choices)}; got {value!r}")


def check_hidden(name: str, value: tuple[int, ...]) -> None:
    """`name` must be a non-empty tuple of positive layer widths."""
    ok = isinstance(value, tuple) and len(value) > 0 and all(isinstance(h, int) and h > 0 for h in value)
    require(ok, f"{name} must be a non-empty tuple of positive ints, got {value!r}")


def all_finite(tree: Any) -> jax.Array:
    """True when every leaf of `tree` is finite (a scalar bool array)."""
    leaves = [jnp.all(jnp.isfinite(x)) for x in jax.tree.leaves(tree) if jnp.issubdtype(x.dtype, jnp.inexact)]
    return jnp.all(jnp.stack(leaves)) if leaves else jnp.array(True)


RECORD_DTYPES = {
    "length": jnp.int32,
    "return": jnp.float32,
    "cum_steps": jnp.int32,
    "loss": jnp.float32,
    "value_mean": jnp.float32,
    "finite": jnp.bool_,
}


def empty_records(n: int, extra: tuple[str, ...] = ()) -> dict[str, jax.Array]:
    """A length-`n` buffer for the per-episode records (`extra` float32 keys, e.g. "epsilon")."""
    dtypes = RECORD_DTYPES | {k: jnp.float32 for k in extra}
    return {k: jnp.zeros((n,), d) for k, d in dtypes.items()}


def write_record(records: dict, index: jax.Array, row: dict, when: jax.Array | bool = True) -> dict:
    """`records` with entry `index` set to `row` (same keys) where `when` holds."""
    out = {}
    for k, buf in records.items():
        value = jnp.asarray(row[k], buf.dtype)
        out[k] = buf.at[index].set(jnp.where(when, value, buf[index]), mode="drop")
    return out


def safe_mean(total: jax.Array, count: jax.Array) -> jax.Array:
    """total / count, NaN where count is 0."""
    return jnp.where(count > 0, total / jnp.maximum(count, 1), jnp.nan).astype(jnp.float32)
