"""DQN's exploration schedule: epsilon after a number of environment steps."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp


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
