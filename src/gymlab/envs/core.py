"""The pure environment contract: a stateless env object, `EnvParams` and `EnvState` pytrees.

Subclasses write `_reset(key, params)`, `_step(key, state, action, params)`, `default_params` and
the two sizes; the base class fills in default params and `step` adds the auto-reset. Every method is
a pure function of its arguments, so it works under `jax.jit`, `jax.vmap` and `lax.scan`. Actions are
not range-checked inside compiled code (the Gymnasium classes check them).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import jax
import jax.numpy as jnp


def float_dtype():
    """The dtype of the envs' states: float64 when JAX's x64 mode is on, else float32."""
    return jax.dtypes.canonicalize_dtype(jnp.float64)


def time_limit(time, terminated, params):
    """Gymnasium's TimeLimit, with `truncated` kept apart: the limit reached and not terminated."""
    return (time >= params.max_steps_in_episode) & jnp.logical_not(terminated)


@dataclasses.dataclass(frozen=True)
class Environment:
    """Base class: `reset`, `step` (auto-reset) and `step_env` (no reset) as pure functions."""

    @property
    def num_actions(self) -> int:
        """Number of discrete actions."""
        raise NotImplementedError

    @property
    def observation_shape(self) -> tuple[int, ...]:
        """Shape of one observation (float32)."""
        raise NotImplementedError

    def default_params(self) -> Any:
        """The parameters of the env's default version."""
        raise NotImplementedError

    def _reset(self, key: jax.Array, params: Any) -> tuple[jax.Array, Any]:
        raise NotImplementedError

    def _step(self, key: jax.Array, state: Any, action: jax.Array, params: Any):
        """Transition; draws only from keys folded from `key` (the reset draws from `key` itself)."""
        raise NotImplementedError

    def reset(self, key: jax.Array, params: Any | None = None) -> tuple[jax.Array, Any]:
        """First observation and state of an episode (default params if none given)."""
        return self._reset(key, self.default_params() if params is None else params)

    def step_env(self, key: jax.Array, state: Any, action: jax.Array, params: Any | None = None):
        """One step without reset: (obs, state, reward, terminated, truncated, {"final_obs": obs})."""
        params = self.default_params() if params is None else params
        obs, state, reward, terminated, truncated = self._step(key, state, action, params)
        return obs, state, reward, terminated, truncated, {"final_obs": obs}

    def step(self, key: jax.Array, state: Any, action: jax.Array, params: Any | None = None):
        """One step; when the episode ends, obs/state are the next episode's first ones.

        `info["final_obs"]` is the last observation of the step (the true final one when it ended).
        """
        params = self.default_params() if params is None else params
        # The reset draws from `key` itself (splitting it costs as much as the physics); an env whose
        # transition is random must fold the key (see Acrobot's torque noise).
        obs_step, state_step, reward, terminated, truncated = self._step(key, state, action, params)
        obs_reset, state_reset = self._reset(key, params)
        done = terminated | truncated
        state = jax.tree.map(lambda r, s: jnp.where(done, r, s), state_reset, state_step)
        obs = jnp.where(done, obs_reset, obs_step)
        return obs, state, reward, terminated, truncated, {"final_obs": obs_step}
