"""Straightforward reference loops that the optimized trainers must match bit for bit.

They are the loops as first written (before the speed work of issue 13): DQN checking its params every
step; REINFORCE's episode as a fixed-size `lax.scan` over all max_steps steps with the returns a
reverse scan over all of them.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jax import lax

from gymlab.agents.core import networks
from gymlab.agents.dqn import loop as dqn
from gymlab.agents.reinforce import loop as reinforce
from gymlab.agents.reinforce import losses


def scan_returns(rewards, mask, gamma):
    """G_t by a reverse scan over every step (padding included), 0 on padding steps."""
    rewards = jnp.where(mask, rewards, 0.0)

    def back(g_next, r):
        g = r + gamma * g_next
        return g, g

    _, returns = lax.scan(back, jnp.zeros((), rewards.dtype), rewards, reverse=True)
    return jnp.where(mask, returns, 0.0)


class ScanReinforceTrainer(reinforce.ReinforceTrainer):
    """REINFORCE whose episodes always scan all max_steps steps, batched as a plain vmap of `_run` over
    fixed groups (no regrouping, updates on the whole buffers)."""

    run_device = None

    def rollout(self, policy, key):
        env, params = self.env, self.env_params
        k_reset, k_steps = jax.random.split(key)
        obs, state = env.reset(k_reset, params)

        def step(c, k):
            obs, state, alive = c
            k_act, k_env = jax.random.split(k)
            action = jax.random.categorical(k_act, networks.mlp_apply(policy, obs)).astype(jnp.int32)
            next_obs, next_state, reward, terminated, truncated, _ = env.step_env(k_env, state, action, params)
            out = (jnp.where(alive, obs, 0.0), action, jnp.where(alive, reward, 0.0), alive)
            done = jnp.logical_or(terminated, truncated)
            keep = lambda new, old: jnp.where(alive, new, old)  # noqa: E731
            nxt = (keep(next_obs, obs), jax.tree.map(keep, next_state, state), jnp.logical_and(alive, ~done))
            return nxt, out

        _, traj = lax.scan(step, (obs, state, jnp.array(True)), jax.random.split(k_steps, self.max_steps))
        return traj

    def episode_losses(self, policy, value, obs, action, reward, mask, hp=None):
        c, gamma = self.config, self._hp(hp)["gamma"]
        returns = scan_returns(reward, mask, gamma)
        log_pi = jax.nn.log_softmax(networks.mlp_apply(policy, obs))
        log_prob = jnp.take_along_axis(log_pi, action[:, None], axis=1)[:, 0]
        v = networks.mlp_apply(value, obs)[:, 0]
        pl, vl = losses.reinforce_losses(log_prob, v, returns, mask, gamma, c.discount_policy_gradient)
        return pl, vl, v


class EveryStepCheckDQNTrainer(dqn.DQNTrainer):
    """DQN checking its params' finiteness every step (the loop before issue 13)."""

    check_params_every_step = True
