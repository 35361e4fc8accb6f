"""Pytrees to flat "a/b/c"-named numpy arrays and back, for safetensors files."""

from __future__ import annotations

from collections.abc import Collection
from typing import Any

import numpy as np

from gymlab.errors import ExperimentError


def _key_name(entry: Any) -> str:
    """One path entry of jax.tree_util as a plain name: dict key, attribute or index."""
    for attr in ("key", "name", "idx"):
        if hasattr(entry, attr):
            return str(getattr(entry, attr))
    return str(entry)


def flatten(tree: Any) -> dict[str, np.ndarray]:
    """The leaves of `tree` as numpy arrays named by their path, e.g. "params/Dense_0/kernel"."""
    import jax

    leaves = jax.tree_util.tree_flatten_with_path(tree)[0]
    return {"/".join(_key_name(k) for k in path): np.asarray(leaf) for path, leaf in leaves}


def prefixed(arrays: dict[str, np.ndarray], prefix: str) -> dict[str, np.ndarray]:
    """The arrays of a file whose names start with `prefix` ("carry/", "records/", ...), named without it."""
    return {k.removeprefix(prefix): v for k, v in arrays.items() if k.startswith(prefix)}


def restore_like(template: Any, flat: dict[str, np.ndarray], what: str, optional: Collection[str] = ()) -> Any:
    """`template`'s structure (arrays or ShapeDtypeStructs) filled with the arrays of `flat`; names,
    shapes and dtypes must match. A name in `optional` that `flat` lacks keeps the template's array (a
    traced field added since the carry was saved: the run's config holds the value it was trained with)."""
    import jax

    paths, treedef = jax.tree_util.tree_flatten_with_path(template)
    names = ["/".join(_key_name(k) for k in path) for path, _ in paths]
    leaves = []
    for name, (_, leaf) in zip(names, paths):
        if name not in flat and name in optional and hasattr(leaf, "__array__"):
            leaves.append(leaf)
            continue
        if name not in flat:
            raise ExperimentError(f"{what} lacks the array {name!r}")
        array, shape, dtype = flat[name], tuple(leaf.shape), np.dtype(leaf.dtype)
        if array.shape != shape or array.dtype != dtype:
            raise ExperimentError(f"{what}: {name!r} is {array.dtype}{list(array.shape)}, "
                                  f"expected {dtype}{list(shape)}")
        leaves.append(array)
    extra = sorted(set(flat) - set(names))
    if extra:
        raise ExperimentError(f"{what} has unexpected arrays: {', '.join(extra[:3])}")
    return jax.tree_util.tree_unflatten(treedef, leaves)


def nest(flat: dict[str, np.ndarray]) -> dict[str, Any]:
    """Nested dicts from "a/b/c" names (what a saved parameter file looks like without its model)."""
    root: dict[str, Any] = {}
    for name, array in flat.items():
        *parents, leaf = name.split("/")
        node = root
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = array
    return root
