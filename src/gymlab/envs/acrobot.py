"""Acrobot-v1 as a pure JAX environment (Sutton & Barto's book dynamics, one RK4 step per action)."""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
from gymlab.envs import _struct as struct

from gymlab.envs import dynamics
from gymlab.envs.core import Environment, float_dtype, time_limit


@struct.dataclass
class EnvParams:
    """Physical constants (Gymnasium's defaults), torque noise and the time limit of Acrobot."""

    dt: float = 0.2
    link_length_1: float = 1.0
    link_length_2: float = 1.0
    link_mass_1: float = 1.0
    link_mass_2: float = 1.0
    link_com_pos_1: float = 0.5
    link_com_pos_2: float = 0.5
    link_moi: float = 1.0
    gravity: float = 9.8
    max_vel_1: float = 4 * math.pi
    max_vel_2: float = 9 * math.pi
    max_steps_in_episode: int = 500
    # Torque noise ~ U(-max, max) added to the action's torque; static: 0 compiles without the draw.
    torque_noise_max: float = struct.field(pytree_node=False, default=0.0)
    reset_bound: float = 0.1  # initial state ~ U(-reset_bound, reset_bound)^4, rounded to float32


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
