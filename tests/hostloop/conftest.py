"""Host-loop tests: the JAX-backed Gymnasium env importable, small shared helpers."""

import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

sys.path.insert(0, str(Path(__file__).parent))

from gymlab import agents  # noqa: E402


def keys(*runs: int, seed: int = 0) -> jax.Array:
    """Stacked run keys of runs `runs` of experiment `seed`."""
    return jnp.stack([agents.run_key(seed, i) for i in runs])


def tree_equal(a, b) -> bool:
    """Same structure and bit-identical leaves."""
    la, lb = jax.tree.leaves(a), jax.tree.leaves(b)
    return len(la) == len(lb) and all(np.array_equal(x, y, equal_nan=True) for x, y in zip(la, lb))
