"""REINFORCE with a learned state-value baseline (Sutton & Barto 2nd ed. §13.4, episodic).

Each episode is generated with the current policy in scans of a few steps inside a `lax.while_loop`
that stops after the episode's end, into buffers of `max_steps_in_episode` steps; the steps after the
end are masked out (their observations are zero, so nothing non-finite can leak into the gradients).
Then one update per network over the whole episode: the value step on sum_t delta_t^2 / 2 and the
policy step on -sum_t gamma^t delta_t ln pi (minus entropy_coef * sum_t H(pi(.|S_t)), 0 in the book and
the study), each with its own optimizer and step size (alpha_w, alpha_theta). With plain SGD this is
exactly the book's per-step updates accumulated over the episode with the parameters held fixed during it.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jax import lax

from gymlab.agents.core import batch, networks
from gymlab.agents.core import records as common
from gymlab.agents.core import trainer as base
from gymlab.agents.reinforce import losses
from gymlab.agents.reinforce.config import Config

ROLLOUT_CHUNK = 25  # env steps per scan in the rollout's while_loop (divides 200 and 500)


class ReinforceTrainer(base.Trainer):
    """One run of REINFORCE with baseline; `run_episodes` scans one episode per iteration."""

    batch_mode = "vmap"  # bench/train.py speed, 20 runs: vmap 0.22 vs lax.map 0.41 ms per run-episode
    record_keys = tuple(common.RECORD_DTYPES)

    def __init__(self, config: Config, env_id: str):
        super().__init__(config, env_id)
        c = config
        self.policy_sizes = (self.obs_dim, *c.hidden, self.num_actions)
        self.value_sizes = (self.obs_dim, *c.hidden, 1)
        self.max_steps = int(self.env_params.max_steps_in_episode)
        self.opt_policy, self.opt_value = self.optimizers_for(self.hp_values())  # init is value-free

    def _run(self, carry, n):
        """The loop: n episodes, each generated (`rollout`) then learned from (`update`) and recorded.
        The methods below come in the order this calls them; `run_device` is the same loop for a
        device's runs regrouped by length (speed, same bits)."""
        return lax.scan(self._episode, carry, None, length=n)

    def _episode(self, carry, _):
        """One episode and the update on it: (carry, the episode's record)."""
        key, k_ep = jax.random.split(carry["key"])
        traj = self.rollout(carry["policy"], k_ep)
        carry, loss, value_mean = self.update(dict(carry, key=key), traj)
        return self._recorded(carry, traj, loss, value_mean)

    def rollout(self, policy, key):
        """One episode under `policy`, padded to max_steps: obs [T, d], action, reward, mask [T].

        Scans of ROLLOUT_CHUNK steps in a while_loop that stops after the chunk in which the episode
        ends (under vmap: the group's longest one). Step t uses the t-th of max_steps keys split up
        front, so the bits do not depend on where the loop stops; unvisited padding stays zero
        (action 0), which the update ignores. Chunks, not single steps: under vmap a while_loop
        selects its whole carry, the buffers included, every iteration.
        """
        env, params = self.env, self.env_params
        k_reset, k_steps = jax.random.split(key)
        obs, state = env.reset(k_reset, params)
        T, C = self.max_steps, ROLLOUT_CHUNK
        n = -(-T // C)
        keys = jax.random.split(k_steps, T)
        keys = jnp.concatenate([keys, jnp.repeat(keys[-1:], n * C - T, axis=0)])  # never used: done by T

        def step(c, k):
            obs, state, alive = c
            k_act, k_env = jax.random.split(k)
            action = jax.random.categorical(k_act, networks.mlp_apply(policy, obs)).astype(jnp.int32)
            next_obs, next_state, reward, terminated, truncated, _ = env.step_env(k_env, state, action, params)
            out = (jnp.where(alive, obs, 0.0), action, jnp.where(alive, reward, 0.0), alive)
            done = jnp.logical_or(terminated, truncated)
            # After the end, keep the final state: padding steps never see diverging dynamics.
            keep = lambda new, old: jnp.where(alive, new, old)  # noqa: E731
            nxt = (keep(next_obs, obs), jax.tree.map(keep, next_state, state), jnp.logical_and(alive, ~done))
            return nxt, out

        def chunk(c):
            i, inner, bufs = c
            inner, out = lax.scan(step, inner, lax.dynamic_slice_in_dim(keys, i * C, C))
            return i + 1, inner, tuple(lax.dynamic_update_slice_in_dim(b, o, i * C, 0) for b, o in zip(bufs, out))

        bufs = (jnp.zeros((n * C, *obs.shape), jnp.float32), jnp.zeros((n * C,), jnp.int32),
                jnp.zeros((n * C,), jnp.float32), jnp.zeros((n * C,), jnp.bool_))
        init = (jnp.zeros((), jnp.int32), (obs, state, jnp.array(True)), bufs)
        bufs = lax.while_loop(lambda c: c[1][2] & (c[0] < n), chunk, init)[2]
        return tuple(b[:T] for b in bufs)

    def update(self, carry, traj):
        """Carry after one update of both networks on the episode `traj`; also the loss and mean v."""
        obs, action, reward, mask = traj

        def objective(nets):
            pl, vl, v = self.episode_losses(nets[0], nets[1], obs, action, reward, mask, carry["hp"])
            return pl + vl, v

        (loss, v), (g_policy, g_value) = jax.value_and_grad(objective, has_aux=True)(
            (carry["policy"], carry["value"])
        )
        opt_p, opt_v = self.optimizers_for(carry["hp"])
        up, opt_policy = opt_p.update(g_policy, carry["opt_policy"], carry["policy"])
        uv, opt_value = opt_v.update(g_value, carry["opt_value"], carry["value"])
        policy = jax.tree.map(jnp.add, carry["policy"], up)
        value = jax.tree.map(jnp.add, carry["value"], uv)
        finite = carry["finite"] & jnp.isfinite(loss) & common.all_finite((policy, value))
        new = dict(carry, policy=policy, value=value, opt_policy=opt_policy, opt_value=opt_value, finite=finite)
        value_mean = common.safe_mean(jnp.sum(jnp.where(mask, v, 0.0)), jnp.sum(mask))
        return new, loss, value_mean

    def episode_losses(self, policy, value, obs, action, reward, mask, hp=None):
        """(policy_loss, value_loss, v) of one padded episode."""
        c, hp = self.config, self._hp(hp)
        gamma = hp["gamma"]
        returns = losses.discounted_returns(reward, mask, gamma)
        log_pi = jax.nn.log_softmax(networks.mlp_apply(policy, obs))
        log_prob = jnp.take_along_axis(log_pi, action[:, None], axis=1)[:, 0]
        v = networks.mlp_apply(value, obs)[:, 0]
        entropy = -jnp.sum(jnp.exp(log_pi) * log_pi, axis=1)  # times entropy_coef 0: the same bits as without
        pl, vl = losses.reinforce_losses(log_prob, v, returns, mask, gamma, c.discount_policy_gradient,
                                         entropy, hp["entropy_coef"])
        return pl, vl, v

    def _recorded(self, carry, traj, loss, value_mean):
        """(carry with cum_steps advanced, the episode's record) after the update on `traj`."""
        length = jnp.sum(traj[3]).astype(jnp.int32)
        carry = dict(carry, cum_steps=carry["cum_steps"] + length)
        record = {
            "length": length,
            "return": jnp.sum(traj[2]),
            "cum_steps": carry["cum_steps"],
            "loss": loss,
            "value_mean": value_mean,
            "finite": carry["finite"],
        }
        return carry, record

    def run_device(self, carries, n, group):
        """n episodes of the runs on one device ([runs] leading axis, a multiple of `group`) in vmap groups
        of `group` runs: the same bits as vmapping `_run` over fixed groups, in less time.

        A vmap group steps until its longest episode ends, so before each episode the runs are regrouped
        by the length of their previous one, longest first: runs of similar lengths wait for each other.
        A run's floats do not depend on its group mates (only on the vmap's width), so its bits stay.
        """
        runs = carries["key"].shape[0]

        def group_episode(carries):
            return jax.vmap(self._episode)(carries, None)

        def episode(state, _):  # the carries stay in the last episode's order: one gather per episode
            carries, previous, runs_at = state  # runs_at[i]: the run whose carry is at row i
            order = jnp.argsort(-previous, stable=True)
            grouped = jax.tree.map(lambda x: x[order].reshape(runs // group, group, *x.shape[1:]), carries)
            new, record = batch.map_groups(group_episode, grouped)  # never a loop of one: see there
            new, record = jax.tree.map(lambda x: x.reshape(runs, *x.shape[2:]), (new, record))
            return (new, record["length"], runs_at[order]), (record, runs_at[order])

        state = (carries, jnp.zeros((runs,), jnp.int32), jnp.arange(runs))  # no previous episode: as given
        (carries, _, runs_at), (records, rows_runs) = lax.scan(episode, state, None, length=n)
        rows = jnp.argsort(rows_runs, axis=1)  # [n, runs]: the row of each run, per episode
        records = jax.tree.map(lambda x: jnp.take_along_axis(x, rows, axis=1).T, records)
        return jax.tree.map(lambda x: x[jnp.argsort(runs_at)], carries), records

    def _init(self, key):
        key, kp, kv = jax.random.split(key, 3)
        policy = networks.mlp_init(kp, self.policy_sizes)
        value = networks.mlp_init(kv, self.value_sizes)
        return {
            "policy": policy,
            "value": value,
            "opt_policy": self.opt_policy.init(policy),
            "opt_value": self.opt_value.init(value),
            "key": key,
            "cum_steps": jnp.zeros((), jnp.int32),
            "finite": jnp.array(True),
            "hp": self.hp_values(),
        }

    def optimizers_for(self, hp):
        """(policy, value) optimizers with the step sizes of `hp` (traced inside the loop: data)."""
        c = self.config
        return base.make_optimizer(c.optimizer, hp["lr_policy"]), base.make_optimizer(c.optimizer, hp["lr_value"])

    def _greedy(self, params, obs):
        return jnp.argmax(networks.mlp_apply(params["policy"], obs), axis=-1)

    def policy_params(self, carry):
        return {"policy": carry["policy"], "value": carry["value"]}


make_trainer, make_train = base.algorithm_module(Config, ReinforceTrainer)
