"""Run keys computed with numpy: `agents.run_key(seed, i)` for many runs without compiling anything.

JAX computes fold_in(PRNGKey(seed), i) eagerly as four small programs (seed, convert, fold_in, stack)
that every `gymlab train` process compiles again: ~0.25 s of a small experiment's start-up. The same
Threefry-2x32 hash (Salmon et al. 2011, 20 rounds, JAX's key schedule) in numpy gives the same bits
(tests/agents/test_keys.py), for JAX's default PRNG only; `run_keys` uses JAX for anything else.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

_ROTATIONS = ((13, 15, 26, 6), (17, 29, 16, 24))
_PARITY = np.uint32(0x1BD11BDA)


def threefry2x32(key: tuple[int, int], x0: np.ndarray, x1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The Threefry-2x32 hash of the counter pairs (x0[j], x1[j]) under `key` (uint32 arithmetic mod 2**32)."""
    ks = (np.uint32(key[0]), np.uint32(key[1]), np.uint32(key[0]) ^ np.uint32(key[1]) ^ _PARITY)
    x0 = np.asarray(x0, np.uint32) + ks[0]
    x1 = np.asarray(x1, np.uint32) + ks[1]
    for block in range(5):
        for r in _ROTATIONS[block % 2]:
            x0 = x0 + x1
            x1 = ((x1 << np.uint32(r)) | (x1 >> np.uint32(32 - r))) ^ x0
        x0 = x0 + ks[(block + 1) % 3]
        x1 = x1 + ks[(block + 2) % 3] + np.uint32(block + 1)
    return x0, x1


def seed_key(seed: int, x64: bool) -> tuple[int, int]:
    """jax.random.PRNGKey(seed)'s two words: (high, low) 32 bits of the int64 seed; the high word is 0
    without x64, where JAX first narrows the seed to 32 bits."""
    seed = int(seed) & 0xFFFFFFFFFFFFFFFF  # the int64 bit pattern
    return ((seed >> 32) if x64 else 0), seed & 0xFFFFFFFF


def run_keys(seed: int, runs: Sequence[int], x64: bool = False) -> np.ndarray:
    """uint32[len(runs), 2]: fold_in(PRNGKey(seed), i) for every run index i (0 <= i < 2**31)."""
    idx = np.asarray(list(runs), dtype=np.int64)
    if idx.size and (idx.min() < 0 or idx.max() >= 2**31):
        raise ValueError("run indices must lie in [0, 2**31)")
    with np.errstate(over="ignore"):
        y0, y1 = threefry2x32(seed_key(seed, x64), np.zeros(idx.size, np.uint32), idx.astype(np.uint32))
    return np.stack([y0, y1], axis=1).astype(np.uint32)
