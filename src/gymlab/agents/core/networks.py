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


def orthogonal(key: jax.Array, fan_in: int, fan_out: int, gain: float) -> jax.Array:
    """A [fan_in, fan_out] weight as torch.nn.init.orthogonal_ makes the [fan_out, fan_in] one (then
    transposed to gymlab's layout): the Q of the QR of a normal matrix, signs fixed so R's diagonal is
    positive, times `gain`.

    The QR is Gram-Schmidt with re-orthogonalisation in plain JAX ops (whose R has a positive diagonal
    by construction), not LAPACK: jaxlib's CPU QR calls OpenBLAS, which deadlocked when two host devices
    called it at once (runs sharded over devices all initialise together)."""
    rows, cols = fan_out, fan_in
    tall = jax.random.normal(key, (max(rows, cols), min(rows, cols)), jnp.float32)
    n = tall.shape[1]

    def column(j, q):
        v = tall[:, j]
        for _ in range(2):  # twice: orthogonal to working precision
            v = v - q @ ((q.T @ v) * (jnp.arange(n) < j))
        return q.at[:, j].set(v / jnp.linalg.norm(v))

    q = jax.lax.fori_loop(0, n, column, jnp.zeros_like(tall))
    torch_weight = q if rows >= cols else q.T  # [fan_out, fan_in]
    return gain * torch_weight.T


def mlp_init_orthogonal(key: jax.Array, sizes: tuple[int, ...], out_gain: float,
                        hidden_gain: float = 2.0**0.5) -> Params:
    """Params of an MLP initialised as CleanRL's `layer_init`: orthogonal weights (gain `hidden_gain` for
    hidden layers, `out_gain` for the output layer), zero biases."""
    keys = jax.random.split(key, len(sizes) - 1)
    params = {}
    for i, (k, fan_in, fan_out) in enumerate(zip(keys, sizes[:-1], sizes[1:])):
        gain = out_gain if i == len(sizes) - 2 else hidden_gain
        params[f"layer_{i}"] = {"w": orthogonal(k, fan_in, fan_out, gain), "b": jnp.zeros((fan_out,), jnp.float32)}
    return params


def mlp_apply(params: Params, x: jax.Array, activation=jax.nn.relu) -> jax.Array:
    """Forward pass: `activation` (ReLU, as the study's nets) between layers, linear output; `x` is [..., in]."""
    n = len(params)
    for i in range(n):
        layer = params[f"layer_{i}"]
        x = x @ layer["w"] + layer["b"]
        if i < n - 1:
            x = activation(x)
    return x


def mlp_matmul_flops(sizes: tuple[int, ...], rows: int) -> int:
    """FLOPs of the matmuls of one forward pass over `rows` inputs (2 per multiply-add)."""
    return 2 * rows * sum(a * b for a, b in zip(sizes[:-1], sizes[1:]))
