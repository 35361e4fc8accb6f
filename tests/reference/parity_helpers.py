"""Shared pieces of the update parity tests: gymlab params <-> torch modules, the largest difference."""

from __future__ import annotations

import jax
import numpy as np

from gymlab.reference import nets


def torch_net_like(params: dict):
    """A reference MLP holding exactly gymlab's `params` (its widths read from them)."""
    sizes = [np.asarray(params["layer_0"]["w"]).shape[0]]
    sizes += [np.asarray(params[f"layer_{i}"]["w"]).shape[1] for i in range(len(params))]
    return nets.load_gymlab(nets.MLP(tuple(sizes)), params)


def max_abs_diff(gymlab_params: dict, net) -> float:
    """Largest |gymlab - torch| over every weight and bias."""
    ours = jax.tree.leaves(jax.device_get(gymlab_params))
    theirs = jax.tree.leaves(nets.to_gymlab(net))
    return max(float(np.max(np.abs(np.asarray(a) - b))) for a, b in zip(ours, theirs))
