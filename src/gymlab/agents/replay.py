"""A circular replay memory held in fixed-size arrays, and the exploration schedule."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp


def memory_init(capacity: int, obs_shape: tuple[int, ...]) -> dict[str, jax.Array]:
    """An empty memory of `capacity` transitions (s, a, r, s', terminated, truncated)."""
    return {
        "obs": jnp.zeros((capacity, *obs_shape), jnp.float32),
        "action": jnp.zeros((capacity,), jnp.int32),
        "reward": jnp.zeros((capacity,), jnp.float32),
        "next_obs": jnp.zeros((capacity, *obs_shape), jnp.float32),
        "terminated": jnp.zeros((capacity,), jnp.bool_),
        "truncated": jnp.zeros((capacity,), jnp.bool_),
        "pos": jnp.zeros((), jnp.int32),  # next slot to write
        "size": jnp.zeros((), jnp.int32),  # transitions held, <= capacity
    }


def memory_add(memory: dict, transition: dict) -> dict:
    """`memory` with `transition` written at `pos`; the oldest one is overwritten once full."""
    capacity = memory["action"].shape[0]
    pos = memory["pos"]
    out = {k: memory[k].at[pos].set(jnp.asarray(v, memory[k].dtype)) for k, v in transition.items()}
    out["pos"] = (pos + 1) % capacity
    out["size"] = jnp.minimum(memory["size"] + 1, capacity)
    return out


def memory_sample(memory: dict, key: jax.Array, batch_size: int) -> dict:
    """`batch_size` transitions drawn uniformly, with replacement, from the `size` held ones."""
    idx = jax.random.randint(key, (batch_size,), 0, jnp.maximum(memory["size"], 1))
    return {k: v[idx] for k, v in memory.items() if k not in ("pos", "size")}


def epsilon_at(step: jax.Array, start: float, end: float, decay: float, schedule: str, linear_steps: int,
               log_decay: jax.Array | None = None):
    """epsilon after `step` environment steps: start * decay^step floored at `end` ("exponential", the
    study's), or a straight line from start to end over `linear_steps` steps ("linear"). `log_decay`:
    ln(decay) computed beforehand (when `decay` is traced data)."""
    step = jnp.asarray(step, jnp.float32)
    if schedule == "exponential":
        # exp(step * ln decay) with ln taken in float64: float32(0.999)^t drifts by 1e-5 at t = 1000
        log_decay = jnp.float32(math.log(decay)) if log_decay is None else log_decay
        return jnp.maximum(end, start * jnp.exp(step * log_decay))
    frac = jnp.minimum(step / linear_steps, 1.0)
    return start + frac * (end - start)
