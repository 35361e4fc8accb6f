"""Acrobot-v1 as a pure JAX environment (Sutton & Barto's book dynamics, one RK4 step per action)."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from gymlab.envs import _struct as struct
from gymlab.envs import dynamics
from gymlab.envs.core import Environment, float_dtype, time_limit
from gymlab.envs.params import AcrobotParams

EnvParams = jax.tree_util.register_dataclass(AcrobotParams)  # a pytree; static fields are compile-time


@struct.dataclass
class EnvState:
    """The two joint angles (theta2 relative to link 1), their velocities, steps taken."""

    theta1: jax.Array
    theta2: jax.Array
    dtheta1: jax.Array
    dtheta2: jax.Array
    time: jax.Array


def components(state: EnvState) -> tuple:
    """(theta1, theta2, dtheta1, dtheta2)."""
    return state.theta1, state.theta2, state.dtheta1, state.dtheta2


def observation(state: EnvState) -> jax.Array:
    """float32 [cos theta1, sin theta1, cos theta2, sin theta2, dtheta1, dtheta2]."""
    return jnp.stack(dynamics.acrobot_observation(components(state), jnp)).astype(jnp.float32)


@dataclasses.dataclass(frozen=True)
class Acrobot(Environment):
    """Swing the tip of a two-link chain above the goal line; -1 per step, 0 on the terminal step."""

    @property
    def num_actions(self) -> int:
        return 3

    @property
    def observation_shape(self) -> tuple[int, ...]:
        return (6,)

    def default_params(self) -> EnvParams:
        return EnvParams()

    def _reset(self, key, params):
        b = params.reset_bound
        # Gymnasium draws in float64 and keeps the state as float32 until the first step.
        draw = jax.random.uniform(key, (4,), float_dtype(), -b, b).astype(jnp.float32)
        theta1, theta2, dtheta1, dtheta2 = draw.astype(float_dtype())
        state = EnvState(theta1, theta2, dtheta1, dtheta2, jnp.zeros((), jnp.int32))
        return observation(state), state

    def _step(self, key, state, action, params):
        torque = jnp.asarray(action, float_dtype()) - 1.0  # actions 0, 1, 2 -> torque -1, 0, +1
        if params.torque_noise_max > 0:
            noise_max = params.torque_noise_max
            noise_key = jax.random.fold_in(key, 1)  # independent of the auto-reset's draw from `key`
            torque = torque + jax.random.uniform(noise_key, (), float_dtype(), -noise_max, noise_max)
        new = dynamics.acrobot_step(components(state), torque, params, jnp)
        state = EnvState(*new, state.time + 1)
        terminated = dynamics.acrobot_terminated(new, jnp)
        truncated = time_limit(state.time, terminated, params)
        reward = jnp.where(terminated, 0.0, -1.0).astype(jnp.float32)
        return observation(state), state, reward, terminated, truncated
