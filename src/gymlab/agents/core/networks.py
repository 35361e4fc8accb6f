"""Small multilayer perceptrons as pure functions over a params pytree.

Initialised as PyTorch's `nn.Linear` (weights and biases uniform in ±1/sqrt(fan_in)), because the
study's code is PyTorch. Params are `{"layer_0": {"w": [in, out], "b": [out]}, ...}`: plain arrays with
stable names, so they save to safetensors as "layer_0/w".
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

Params = dict[str, dict[str, jax.Array]]


def mlp_init(key: jax.Array, sizes: tuple[int, ...]) -> Params:
    """Params of an MLP with layer widths `sizes` (input first, output last)."""
    keys = jax.random.split(key, len(sizes) - 1)
    params = {}
    for i, (k, fan_in, fan_out) in enumerate(zip(keys, sizes[:-1], sizes[1:])):
        kw, kb = jax.random.split(k)
        bound = 1.0 / jnp.sqrt(fan_in)
        params[f"layer_{i}"] = {
            "w": jax.random.uniform(kw, (fan_in, fan_out), jnp.float32, -bound, bound),
            "b": jax.random.uniform(kb, (fan_out,), jnp.float32, -bound, bound),
        }
    return params


def mlp_apply(params: Params, x: jax.Array) -> jax.Array:
    """Forward pass: ReLU between layers, linear output; `x` is [..., in]."""
    n = len(params)
    for i in range(n):
        layer = params[f"layer_{i}"]
        x = x @ layer["w"] + layer["b"]
        if i < n - 1:
            x = jax.nn.relu(x)
    return x


def mlp_matmul_flops(sizes: tuple[int, ...], rows: int) -> int:
    """FLOPs of the matmuls of one forward pass over `rows` inputs (2 per multiply-add)."""
    return 2 * rows * sum(a * b for a, b in zip(sizes[:-1], sizes[1:]))
