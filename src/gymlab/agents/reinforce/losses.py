"""REINFORCE's learning rule as pure functions: the returns G_t and the episode's two losses."""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jax import lax


def discounted_returns(rewards: jax.Array, mask: jax.Array, gamma: float, chunk: int = 25) -> jax.Array:
    """G_t = sum_{k>t} gamma^(k-t-1) R_k over the valid steps (`mask`, a prefix: an episode's steps);
    0 on padding steps.

    A reverse scan over chunks of `chunk` steps, in a while_loop from the chunk holding the last valid
    step: it pays for the episode's length, not the buffer's, with the same float operations as one
    reverse scan over all steps (whose padding only carries G = 0). Chunks, not single steps: under
    vmap a while_loop selects its whole carry every iteration.
    """
    T = rewards.shape[0]
    n = -(-T // chunk)
    rewards = jnp.pad(jnp.where(mask, rewards, 0.0), (0, n * chunk - T))

    def back(g_next, r):
        g = r + gamma * g_next
        return g, g

    def chunk_back(c):
        i, g, out = c
        g, seg = lax.scan(back, g, lax.dynamic_slice_in_dim(rewards, i * chunk, chunk), reverse=True)
        return i - 1, g, lax.dynamic_update_slice_in_dim(out, seg, i * chunk, 0)

    last = (jnp.sum(mask.astype(jnp.int32)) - 1) // chunk  # -1 for an empty episode: no iteration
    init = (last, jnp.zeros((), rewards.dtype), jnp.zeros_like(rewards))
    return jnp.where(mask, lax.while_loop(lambda c: c[0] >= 0, chunk_back, init)[2][:T], 0.0)


def reinforce_losses(
    log_prob: jax.Array, value: jax.Array, returns: jax.Array, mask: jax.Array, gamma: float, discount_t: bool,
    entropy: jax.Array | None = None, entropy_coef: float = 0.0,
) -> tuple[jax.Array, jax.Array]:
    """(policy_loss, value_loss) of one episode (Sutton & Barto §13.4).

    delta_t = G_t - v(S_t); value_loss = sum_t delta_t^2 / 2, whose gradient is -sum_t delta_t grad v,
    the book's w-step; policy_loss = -sum_t gamma^t delta_t ln pi(A_t|S_t) with delta held constant,
    the book's theta-step (gamma^t dropped when `discount_t` is False). With `entropy` (H(pi(.|S_t)) per
    step) the policy loss also subtracts entropy_coef * sum_t H_t, a bonus that keeps the policy from
    becoming deterministic before it has seen a reward worth learning from. Sums run over valid steps only.
    """
    delta = jnp.where(mask, returns - value, 0.0)
    t = jnp.arange(log_prob.shape[0], dtype=log_prob.dtype)
    weight = gamma**t if discount_t else jnp.ones_like(t)
    policy_loss = -jnp.sum(jnp.where(mask, weight * lax.stop_gradient(delta) * log_prob, 0.0))
    if entropy is not None:
        policy_loss = policy_loss - entropy_coef * jnp.sum(jnp.where(mask, entropy, 0.0))
    value_loss = 0.5 * jnp.sum(delta**2)
    return policy_loss, value_loss
