"""REINFORCE's batched host loop: all runs play one episode each on their Gymnasium envs, then update.

An episode round mirrors one iteration of `ReinforceTrainer._run`'s scan: the carry's key gives the
reset key and the per-step keys exactly as `rollout` splits them, the actions are sampled by one
compiled call per step for all runs, and the played episode, padded to the time limit as `rollout`
pads it (zero observations and rewards, mask False), goes through the trainer's own episode step.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from gymlab.agents.core import networks
from gymlab.agents.core import records as common
from gymlab.agents.host.batch import HostLoop, unpad


class ReinforceHostLoop(HostLoop):
    """`init(keys)`, `run_episodes(carries, n)` over a leading [runs] axis for a `trainers.HostReinforce`."""

    def __init__(self, trainer: Any, devices=None):
        super().__init__(trainer, devices)
        self._begin = self.compile(self.episode_keys)
        self._act = self.compile(self.act)
        self._update = self.compile(lambda carry, *traj: trainer.episode_update(carry, traj))

    def episode_keys(self, carry: dict) -> tuple[jax.Array, jax.Array]:
        """(reset key, per-step keys [T]) of the next episode, as `_run` and `rollout` split them."""
        _, k_ep = jax.random.split(carry["key"])
        k_reset, k_steps = jax.random.split(k_ep)
        return k_reset, jax.random.split(k_steps, self.trainer.max_steps)

    def act(self, carry: dict, obs: jax.Array, step_keys: jax.Array, t: jax.Array) -> jax.Array:
        """The action `rollout` samples at step t."""
        k_act, _ = jax.random.split(step_keys[t])
        return jax.random.categorical(k_act, networks.mlp_apply(carry["policy"], obs)).astype(jnp.int32)

    def play(self, padded: dict, runs: int, total: int) -> tuple[np.ndarray, ...]:
        """One episode of every run under the current policies, padded: obs [P, T, d], action, reward, mask."""
        t_max, envs = self.trainer.max_steps, self.envs(runs)
        reset_keys, step_keys = self._begin(padded)
        reset_keys = np.asarray(reset_keys)
        obs_t = np.zeros((total, self.trainer.obs_dim), np.float32)
        traj_obs = np.zeros((total, t_max, self.trainer.obs_dim), np.float32)
        traj_action = np.zeros((total, t_max), np.int32)
        traj_reward = np.zeros((total, t_max), np.float32)
        mask = np.zeros((total, t_max), bool)
        for r, env in enumerate(envs):
            obs_t[r] = self.reset(env, reset_keys[r])
        alive = np.arange(total) < runs
        for t in range(t_max):
            if not alive.any():
                break
            action = np.asarray(self._act(padded, obs_t, step_keys, np.full(total, t, np.int32)))
            for r in np.flatnonzero(alive):
                traj_obs[r, t], traj_action[r, t], mask[r, t] = obs_t[r], action[r], True
                obs_t[r], traj_reward[r, t], terminated, truncated = self.step(envs[r], action[r])
                alive[r] = not (terminated or truncated)
        return traj_obs, traj_action, traj_reward, mask

    def run_episodes(self, carries: dict, n: int) -> tuple[dict, dict]:
        """The next n episodes of every run: (carries, records [runs, n])."""
        padded, runs, total = self.pad(carries)
        rows = []
        for _ in range(n):
            padded, row = self._update(padded, *self.play(padded, runs, total))
            rows.append(jax.device_get(row))
        records = {k: np.stack([row[k][:runs] for row in rows], axis=1).astype(d)
                   for k, d in common.RECORD_DTYPES.items()}
        return unpad(padded, runs), records
