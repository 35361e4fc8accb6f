"""Shared pieces of the update parity tests: gymlab params <-> torch modules, the largest difference."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import torch

from gymlab.reference import nets


def torch_net_like(params: dict):
    """A reference MLP holding exactly gymlab's `params` (its widths and dtype read from them)."""
    first = np.asarray(params["layer_0"]["w"])
    sizes = [first.shape[0]] + [np.asarray(params[f"layer_{i}"]["w"]).shape[1] for i in range(len(params))]
    return nets.load_gymlab(nets.MLP(tuple(sizes)).to(getattr(torch, first.dtype.name)), params)


def as_dtype(tree, dtype):
    """Every floating leaf of `tree` (arrays or numpy scalars) cast to `dtype`; other leaves unchanged."""
    return jax.tree.map(lambda x: x.astype(dtype) if jnp.issubdtype(x.dtype, jnp.floating) else x, tree)


def max_abs_diff(gymlab_params: dict, net) -> float:
    """Largest |gymlab - torch| over every weight and bias."""
    ours = jax.tree.leaves(jax.device_get(gymlab_params))
    theirs = jax.tree.leaves(nets.to_gymlab(net))
    return max(float(np.max(np.abs(np.asarray(a) - b))) for a, b in zip(ours, theirs))
