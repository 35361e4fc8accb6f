"""DQN's learning rule as pure functions: the TD target, the Huber loss, the soft target update."""

from __future__ import annotations

import jax
import jax.numpy as jnp


def td_target(
    reward: jax.Array, q_next_max: jax.Array, terminated: jax.Array, truncated: jax.Array, gamma: float,
    bootstrap_on_truncation: bool,
) -> jax.Array:
    """r + gamma * max_a Q'(s', a), without the bootstrap term at termination (and at truncation too
    when `bootstrap_on_truncation` is False, the PyTorch tutorial's choice)."""
    stop = terminated if bootstrap_on_truncation else jnp.logical_or(terminated, truncated)
    return reward + gamma * jnp.where(stop, 0.0, q_next_max)


def huber(x: jax.Array, delta: float = 1.0) -> jax.Array:
    """Huber loss (PyTorch SmoothL1Loss with beta = delta, times delta): x^2/2 inside, linear outside."""
    a = jnp.abs(x)
    return jnp.where(a <= delta, 0.5 * x**2, delta * (a - 0.5 * delta))


def soft_update(target, online, tau: float):
    """theta' <- tau * theta + (1 - tau) * theta'."""
    return jax.tree.map(lambda t, o: tau * o + (1.0 - tau) * t, target, online)
