"""CartPole as a pure JAX environment; `CartPole-v0` and `CartPole-v1` differ only in `EnvParams`."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from gymlab.envs import _struct as struct
from gymlab.envs import dynamics
from gymlab.envs.core import Environment, float_dtype, time_limit
from gymlab.envs.params import CartPoleParams

EnvParams = jax.tree_util.register_dataclass(CartPoleParams)  # a pytree; static fields are compile-time


@struct.dataclass
class EnvState:
    """Cart position and velocity, pole angle and angular velocity, steps taken in the episode."""

    x: jax.Array
    x_dot: jax.Array
    theta: jax.Array
    theta_dot: jax.Array
    time: jax.Array


def observation(state: EnvState) -> jax.Array:
    """float32 [x, x_dot, theta, theta_dot]."""
    return jnp.stack([state.x, state.x_dot, state.theta, state.theta_dot]).astype(jnp.float32)


@dataclasses.dataclass(frozen=True)
class CartPole(Environment):
    """Push a cart left or right to keep its pole upright; +1 per step, the last one included."""

    @property
    def num_actions(self) -> int:
        return 2

    @property
    def observation_shape(self) -> tuple[int, ...]:
        return (4,)

    def default_params(self) -> EnvParams:
        return EnvParams()

    def _reset(self, key, params):
        b = params.reset_bound
        x, x_dot, theta, theta_dot = jax.random.uniform(key, (4,), float_dtype(), -b, b)
        state = EnvState(x, x_dot, theta, theta_dot, jnp.zeros((), jnp.int32))
        return observation(state), state

    def _step(self, key, state, action, params):
        components = (state.x, state.x_dot, state.theta, state.theta_dot)
        x, x_dot, theta, theta_dot = dynamics.cartpole_step(components, action, params, jnp)
        state = EnvState(x, x_dot, theta, theta_dot, state.time + 1)
        terminated = dynamics.cartpole_terminated((x, x_dot, theta, theta_dot), params)
        truncated = time_limit(state.time, terminated, params)
        reward = jnp.ones((), jnp.float32)
        return observation(state), state, reward, terminated, truncated
