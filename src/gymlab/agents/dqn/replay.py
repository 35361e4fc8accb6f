"""A circular replay memory held in fixed-size arrays, and the uniform draws of its mini-batches."""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
from jax import lax


def memory_init(capacity: int, obs_shape: tuple[int, ...]) -> dict[str, jax.Array]:
    """An empty memory of `capacity` transitions (s, a, r, s', terminated, truncated)."""
    return {
        "obs": jnp.zeros((capacity, *obs_shape), jnp.float32),
        "action": jnp.zeros((capacity,), jnp.int32),
        "reward": jnp.zeros((capacity,), jnp.float32),
        "next_obs": jnp.zeros((capacity, *obs_shape), jnp.float32),
        "terminated": jnp.zeros((capacity,), jnp.bool_),
        "truncated": jnp.zeros((capacity,), jnp.bool_),
        "pos": jnp.zeros((), jnp.int32),  # next slot to write
        "size": jnp.zeros((), jnp.int32),  # transitions held, <= capacity
    }


def memory_add(memory: dict, transition: dict) -> dict:
    """`memory` with `transition` written at `pos`; the oldest one is overwritten once full."""
    capacity = memory["action"].shape[0]
    pos = memory["pos"]
    out = {k: memory[k].at[pos].set(jnp.asarray(v, memory[k].dtype)) for k, v in transition.items()}
    out["pos"] = (pos + 1) % capacity
    out["size"] = jnp.minimum(memory["size"] + 1, capacity)
    return out


def memory_sample(memory: dict, key: jax.Array, batch_size: int, *, replacement: bool) -> dict:
    """`batch_size` transitions drawn uniformly from the `size` held ones: with replacement, or without
    (as Python's random.sample, the tutorial's; needs size >= batch_size)."""
    size = jnp.maximum(memory["size"], 1)
    if replacement:
        idx = randint_below(key, (batch_size,), size)
    else:
        idx = sample_distinct(key, size, batch_size, memory["action"].shape[0])
    return {k: v[idx] for k, v in memory.items() if k not in ("pos", "size")}


def sample_distinct(key: jax.Array, size: jax.Array, k: int, capacity: int, small: int | None = None) -> jax.Array:
    """k distinct indices in [0, size), size <= capacity, uniform over ordered k-samples like random.sample.

    Up to `small` (default 4k): the first k of a partial Fisher-Yates shuffle, k sequential swaps: exact
    but slow, and only for a run's first few hundred steps. Above: k draws with replacement, then slots
    holding a value that an earlier slot holds get fresh draws (a few per round) until all differ. That
    rule sees only which values are equal, so renaming the values maps each run of it onto an equally
    likely one: the result is uniform over ordered k-samples. A duplicate occurs with probability about
    k^2 / (2 size) (0.56 for 128 of 10k), so past `small` it is one check and rarely a second round.
    """
    small = 4 * k if small is None else small
    k_draw, k_redraw = jax.random.split(key)
    return lax.cond(size <= small, lambda: _fisher_yates(k_draw, size, k, small),
                    lambda: _redraw_duplicates(k_draw, k_redraw, size, k, capacity))


def _fisher_yates(key, size, k, window):
    """The first k of a uniform shuffle of arange(size), size <= window: swap slot i with one of [i, size)."""
    picks = jax.random.randint(key, (k,), jnp.arange(k), jnp.maximum(size, k))

    def swap(i, perm):
        j = picks[i]
        return perm.at[i].set(perm[j]).at[j].set(perm[i])

    return lax.fori_loop(0, k, swap, jnp.arange(max(window, k), dtype=jnp.int32))[:k]


def randint_below(key: jax.Array, shape: tuple[int, ...], n: jax.Array) -> jax.Array:
    """`jax.random.randint(key, shape, 0, n)` (int32, traced n >= 1) bit for bit, several times faster on
    CPU: its three remainders by a traced n are scalar divisions per element; here a multiply (Barrett)."""
    k_hi, k_lo = jax.random.split(key)  # as randint: 64 random bits per value, reduced mod n
    hi, lo = jax.random.bits(k_hi, shape, jnp.uint32), jax.random.bits(k_lo, shape, jnp.uint32)
    span = jnp.asarray(n).astype(jnp.uint32)
    inverse = jnp.uint32(0xFFFFFFFF) // span
    mult = lax.rem(jnp.uint32(1 << 16), span)  # 2^32 mod n, as randint takes it (uint32 wrap-around too)
    mult = lax.rem(mult * mult, span)
    rem = functools.partial(_rem, d=span, inverse=inverse)
    return rem(rem(hi) * mult + rem(lo)).astype(jnp.int32)


def _rem(x, d, inverse):
    """x % d for uint32 x and d >= 1 given inverse = (2^32 - 1) // d: the quotient's estimate
    mulhi(x, inverse) is q or q - 1, so one correction makes it exact."""
    r = x - _mulhi32(x, inverse) * d
    return jnp.where(r >= d, r - d, r)


def _mulhi32(x, m):
    """The high 32 bits of the 64-bit products of uint32 arrays, from 16-bit halves (no uint64 in JAX by default)."""
    low = jnp.uint32(0xFFFF)
    x0, x1, m0, m1 = x & low, x >> 16, m & low, m >> 16
    mid = x1 * m0 + ((x0 * m0) >> 16)
    mid2 = x0 * m1 + (mid & low)
    return x1 * m1 + (mid >> 16) + (mid2 >> 16)


def _redraw_duplicates(k_draw, k_redraw, size, k, capacity, per_round: int = 8):
    """k draws; then rounds that give the first `per_round` duplicated slots fresh draws (few values: on
    CPU a randint of more than 128 values costs several times one of 128)."""
    # The earliest slot holding each value wins a scatter-min into a capacity-long table, of the smallest
    # dtype that holds k (filling 10k bytes, not 40k, and a smaller scatter: bench/train.py sampling).
    small_type = next(t for t in (jnp.uint8, jnp.int16, jnp.int32) if k < jnp.iinfo(t).max)
    slots = jnp.arange(k, dtype=small_type)

    def duplicated(idx):
        first = jnp.full((capacity,), k, small_type).at[idx].min(slots)
        return first[idx] != slots

    def redraw(state):
        idx, dup, r = state
        fresh = randint_below(jax.random.fold_in(k_redraw, r), (per_round,), size)
        rank = jnp.cumsum(dup) - 1
        idx = jnp.where(dup & (rank < per_round), fresh[jnp.clip(rank, 0, per_round - 1)], idx)
        return idx, duplicated(idx), r + 1

    idx = randint_below(k_draw, (k,), size)
    return lax.while_loop(lambda s: jnp.any(s[1]), redraw, (idx, duplicated(idx), jnp.zeros((), jnp.int32)))[0]
