"""DQN's batched host loop: every run's Gymnasium env stepped from Python, the agent jitted over runs.

Per environment step one compiled call does, for every run still playing, what one iteration of
`DQNTrainer._run`'s while loop does after its env step (store the transition, one gradient step and
the target update once the memory is large enough, the episode's running sums), then picks the next
action from the updated network. The PRNG keys come from the trainer's own `step_keys`, and the
key of the next reset is the one the compiled env's auto-reset would use, so the same transitions give
the same updates. A run that has played its n episodes idles (`lax.cond`) until the others finish.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from jax import lax

from gymlab.agents.core import networks
from gymlab.agents.core import records as common
from gymlab.agents.host.batch import HostLoop, unpad


class DQNHostLoop(HostLoop):
    """`init(keys)`, `run_episodes(carries, n)` over a leading [runs] axis for a `trainers.HostDQN`."""

    def __init__(self, trainer: Any, devices=None):
        super().__init__(trainer, devices)
        self._act = self.compile(self.act)
        self._step = self.compile(self.observe_and_act)

    def act(self, carry: dict, obs: jax.Array) -> jax.Array:
        """The epsilon-greedy action of `DQNTrainer.env_step` for `obs`, from the carry's key."""
        t = self.trainer
        _, k_act, _, _ = t.step_keys(carry["key"])
        return t.act(carry["online"], obs, carry["cum_steps"], k_act, carry["hp"])[0]

    def observe(self, carry, obs, action, reward, final_obs, terminated, truncated):
        """The compiled loop's step after (obs, action) led to (reward, final_obs, flags): (carry, row, done)."""
        t = self.trainer
        key, _, k_env, k_learn = t.step_keys(carry["key"])
        q_sa = networks.mlp_apply(carry["online"], obs)[action]
        carry = t.store(dict(carry, key=key), obs, action, reward, final_obs, terminated, truncated)
        done = jnp.logical_or(terminated, truncated)
        carry, row = t.learn_and_record(carry, k_learn, reward, done, q_sa)
        # The key the compiled env's auto-reset draws from (envs.core.Environment.step: the step key).
        reset_key = jnp.where(done, k_env, carry["env_state"])
        return dict(carry, env_state=reset_key), row, done

    def observe_and_act(self, carry, obs, action, reward, final_obs, terminated, truncated, active):
        """`observe`, then the next action for `final_obs` (valid unless done); idle unless `active`."""

        def play(carry):
            carry, row, done = self.observe(carry, obs, action, reward, final_obs, terminated, truncated)
            return carry, row, done, self.act(carry, final_obs)

        def idle(carry):
            row = {k: jnp.zeros((), d) for k, d in (common.RECORD_DTYPES | {"epsilon": jnp.float32}).items()}
            return carry, row, jnp.array(False), jnp.zeros((), jnp.int32)

        return lax.cond(active, play, idle, carry)

    def run_episodes(self, carries: dict, n: int) -> tuple[dict, dict]:
        """The next n episodes of every run: (carries, records [runs, n])."""
        padded, runs, total = self.pad(carries)
        envs = self.envs(runs)
        records = {k: np.zeros((runs, n), d) for k, d in (common.RECORD_DTYPES | {"epsilon": jnp.float32}).items()}
        counts = np.zeros(runs, np.int64)
        active = np.arange(total) < runs
        obs = np.zeros((total, self.trainer.obs_dim), np.float32)
        reset_keys = np.asarray(padded["env_state"])
        for r, env in enumerate(envs):
            obs[r] = self.reset(env, reset_keys[r])
        action = np.asarray(self._act(padded, obs))
        reward, final_obs = np.zeros(total, np.float32), obs.copy()
        terminated, truncated = np.zeros(total, bool), np.zeros(total, bool)
        while active.any():
            for r in np.flatnonzero(active):
                final_obs[r], reward[r], terminated[r], truncated[r] = self.step(envs[r], action[r])
            padded, row, done, action = self._step(padded, obs, action, reward, final_obs, terminated, truncated,
                                                   active)
            row, done, action = jax.device_get((row, done, action))
            obs = final_obs.copy()
            ended = np.flatnonzero(done[:runs])
            if ended.size == 0:
                continue
            reset_keys = np.asarray(padded["env_state"])
            for r in ended:
                for k in records:
                    records[k][r, counts[r]] = row[k][r]
                counts[r] += 1
                if counts[r] == n:
                    active[r] = False
                else:
                    obs[r] = self.reset(envs[r], reset_keys[r])
            action = np.asarray(self._act(padded, obs))
        return unpad(padded, runs), records
