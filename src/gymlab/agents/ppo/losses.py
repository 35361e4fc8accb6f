"""PPO's pure functions: log-probabilities, entropy, GAE(λ), the clipped surrogate and the value loss,
each as CleanRL's ppo.py (torch) computes it."""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jax import lax


def log_prob(logits: jax.Array, action: jax.Array) -> jax.Array:
    """ln pi(action) of a categorical distribution over `logits` [..., A]."""
    logp = jax.nn.log_softmax(logits, axis=-1)
    return jnp.take_along_axis(logp, action[..., None], axis=-1)[..., 0]


def entropy(logits: jax.Array) -> jax.Array:
    """Entropy of the categorical distribution over `logits` [..., A]."""
    logp = jax.nn.log_softmax(logits, axis=-1)
    return -jnp.sum(jnp.exp(logp) * logp, axis=-1)


def gae(reward, value, done, next_value, gamma, lam):
    """(advantages, returns = advantages + value) of a rollout [T, N]; `done[t]` ends the episode after
    step t, so nothing flows back across it; `next_value` [N] is V of the observation after the last step."""

    def back(carry, x):
        gae_next, value_next = carry
        r, v, d = x
        nonterminal = 1.0 - d.astype(v.dtype)
        delta = r + gamma * value_next * nonterminal - v
        gae_t = delta + gamma * lam * nonterminal * gae_next
        return (gae_t, v), gae_t

    init = (jnp.zeros_like(next_value), next_value)
    _, adv = lax.scan(back, init, (reward, value, done), reverse=True)
    return adv, adv + value


def clipped_surrogate(new_logprob, old_logprob, advantages, clip, normalize: bool):
    """(pg_loss, approx_kl, clip_frac) of a minibatch: the mean of max(-A r, -A clip(r, 1 - c, 1 + c)),
    with r = pi/pi_old; the advantages normalised with torch's unbiased std when `normalize`."""
    log_ratio = new_logprob - old_logprob
    ratio = jnp.exp(log_ratio)
    approx_kl = lax.stop_gradient(jnp.mean((ratio - 1.0) - log_ratio))
    clip_frac = lax.stop_gradient(jnp.mean((jnp.abs(ratio - 1.0) > clip).astype(jnp.float32)))
    if normalize:
        advantages = (advantages - jnp.mean(advantages)) / (jnp.std(advantages, ddof=1) + 1e-8)
    pg_loss = jnp.mean(jnp.maximum(-advantages * ratio, -advantages * jnp.clip(ratio, 1.0 - clip, 1.0 + clip)))
    return pg_loss, approx_kl, clip_frac


def value_loss(value, old_value, returns, clip, clipped: bool):
    """0.5 * mean((V - G)^2), or with `clipped` the max of that and of V clipped to old_value +- clip."""
    unclipped = (value - returns) ** 2
    if not clipped:
        return 0.5 * jnp.mean(unclipped)
    v_clipped = old_value + jnp.clip(value - old_value, -clip, clip)
    return 0.5 * jnp.mean(jnp.maximum(unclipped, (v_clipped - returns) ** 2))
