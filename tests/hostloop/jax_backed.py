"""A Gymnasium env that steps gymlab's pure JAX env, its reset seed read as the raw PRNG key.

With it the host loop sees exactly the transitions the compiled path sees for the same keys, so the two
paths can be compared update for update.
"""

from __future__ import annotations

import gymnasium
import jax
import numpy as np
from gymnasium import spaces

from gymlab import envs
from gymlab.agents.host.trainers import seed_to_key

ID = "hostloop-test/JaxCartPole-v0"


class JaxBackedEnv(gymnasium.Env):
    """gymlab's JAX `env_id` behind the Gymnasium API; `reset(seed=s)` resets with key seed_to_key(s)."""

    def __init__(self, env_id: str = "CartPole-v0", max_steps: int | None = None):
        overrides = {} if max_steps is None else {"max_steps_in_episode": max_steps}
        self.jax_env, self.params = envs.make(env_id, **overrides)
        shape = self.jax_env.observation_shape
        self.observation_space = spaces.Box(-np.inf, np.inf, shape, np.float32)
        self.action_space = spaces.Discrete(self.jax_env.num_actions)
        self._reset = jax.jit(lambda key: self.jax_env.reset(key, self.params))
        self._step = jax.jit(lambda state, a: self.jax_env.step_env(jax.random.PRNGKey(0), state, a, self.params))
        self._state = None

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        obs, self._state = self._reset(seed_to_key(seed))
        return np.asarray(obs), {}

    def step(self, action):
        obs, self._state, reward, terminated, truncated, _ = self._step(self._state, np.int32(action))
        return np.asarray(obs), float(reward), bool(terminated), bool(truncated), {}


def register() -> str:
    """Register the test env (idempotent); its gymnasium:<id>."""
    if ID not in gymnasium.registry:
        gymnasium.register(ID, entry_point=JaxBackedEnv, max_episode_steps=200, disable_env_checker=True)
    return f"gymnasium:{ID}"
