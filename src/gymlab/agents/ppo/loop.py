"""PPO for discrete actions (Schulman et al. 2017), as CleanRL's `ppo.py` computes it.

One iteration: a rollout of `num_steps` steps of `num_envs` auto-resetting envs (a `lax.scan`), GAE(λ),
then `update_epochs` epochs over `num_minibatches` shuffled minibatches of the clipped surrogate, value
loss and entropy bonus, each one Adam step (torch's, eps 1e-5) after global gradient-norm clipping.

gymlab's records are per episode, so `run_episodes(carry, n)` runs iterations until n more episodes
have finished (in the order (step, env) of the rollouts) and records them; the episodes a rollout
finishes beyond the n-th wait in `carry["pending"]` for the next call. So the iterations, and the bits,
do not depend on how a budget is cut into chunks. Each episode's row carries the statistics of the
update that learned from its rollout (loss, entropy, approximate KL, clip fraction, mean value).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import optax
from jax import lax

from gymlab.agents.core import networks, torch_optim
from gymlab.agents.core import records as common
from gymlab.agents.core import trainer as base
from gymlab.agents.ppo import losses
from gymlab.agents.ppo.config import Config

EXTRA_RECORDS = ("entropy", "approx_kl", "clip_frac")
UPDATE_STATS = ("loss", "value_mean", *EXTRA_RECORDS)


def policy_logits(params, obs):
    """The actor's logits of `obs` [..., obs_dim] (tanh hidden layers, as CleanRL's Agent)."""
    return networks.mlp_apply(params["actor"], obs, jnp.tanh)


def state_value(params, obs):
    """The critic's V(obs) [...]."""
    return networks.mlp_apply(params["critic"], obs, jnp.tanh)[..., 0]


class PPOTrainer(base.Trainer):
    """One run of PPO; `run_episodes` is a while_loop of (rollout + GAE + update) until n episodes end."""

    batch_mode = "vmap"  # runs vmapped in fixed groups (batch.VMAP_GROUP), as rejax vmaps its runs
    record_keys = (*common.RECORD_DTYPES, *EXTRA_RECORDS)

    def __init__(self, config: Config, env_id: str):
        super().__init__(config, env_id)
        self.actor_sizes = (self.obs_dim, *config.hidden, self.num_actions)
        self.critic_sizes = (self.obs_dim, *config.hidden, 1)
        self.optimizer = self.optimizer_for(self.hp_values())  # its init does not depend on the values

    def _run(self, carry, n):
        """The loop: hand over the episodes left pending by the last call, then iterations (`iterate`:
        `rollout`, `advantages`, `update`) until n episodes are recorded. The methods below come in the
        order this calls them."""
        records = common.empty_records(n, extra=EXTRA_RECORDS)
        carry, records, count = self.drain_pending(carry, records, n)

        def body(state):
            carry, records, count = state
            carry, rows, ended = self.iterate(carry)
            carry, records, count = self.record(carry, records, count, rows, ended, n)
            return carry, records, count

        carry, records, _ = lax.while_loop(lambda s: s[2] < n, body, (carry, records, count))
        return carry, records

    def drain_pending(self, carry, records, n):
        """Move up to n pending episode rows into `records`; the rest shift to the front of the queue."""
        pending, waiting = carry["pending"], carry["pending_count"]
        take = jnp.minimum(waiting, n)
        slots = jnp.arange(self.pending_capacity)
        to_records = jnp.where(slots < take, slots, n)  # index n: dropped
        records = {k: v.at[to_records].set(pending[k].astype(v.dtype), mode="drop") for k, v in records.items()}
        shifted = {k: jnp.take(v, slots + take, mode="fill", fill_value=0) for k, v in pending.items()}
        return dict(carry, pending=shifted, pending_count=waiting - take), records, take

    def iterate(self, carry):
        """One PPO iteration: (carry, per-(step, env) rows of the episodes that ended, ended mask [T, N])."""
        key, k_roll, k_perm = jax.random.split(carry["key"], 3)
        carry, traj, ends = self.rollout(dict(carry, key=key), k_roll)
        adv, returns = self.advantages(carry, traj)
        perms = self.permutations(k_perm)
        carry, stats = self.update(carry, dict(traj, advantages=adv, returns=returns), perms)
        rows = dict(ends, **{k: jnp.broadcast_to(stats[k], ends["length"].shape) for k in UPDATE_STATS})
        rows["finite"] = jnp.broadcast_to(carry["finite"], ends["length"].shape)
        return carry, rows, ends.pop("ended")

    def rollout(self, carry, key):
        """`num_steps` steps of every env under the current policy: (carry, trajectory [T, N, ...],
        the finished episodes {length, return, cum_steps, ended} [T, N])."""
        c, hp = self.config, carry["hp"]

        def step(carry, k):
            k_act, k_env = jax.random.split(k)
            obs = carry["obs"]
            logits, value = policy_logits(carry["params"], obs), state_value(carry["params"], obs)
            action = jax.random.categorical(k_act, logits).astype(jnp.int32)
            logprob = losses.log_prob(logits, action)
            next_obs, env_state, reward, terminated, truncated, info = jax.vmap(
                self.env.step, in_axes=(0, 0, 0, None))(jax.random.split(k_env, c.num_envs), carry["env_state"],
                                                       action, self.env_params)
            reward = reward.astype(jnp.float32)
            learn_reward = reward
            if c.bootstrap_on_truncation:  # SB3: the time limit is not the end of the task
                final_value = state_value(carry["params"], info["final_obs"])
                learn_reward = reward + jnp.where(truncated & ~terminated, hp["gamma"] * final_value, 0.0)
            done = terminated | truncated
            cum_steps = carry["cum_steps"] + c.num_envs
            ep_len, ep_ret = carry["ep_length"] + 1, carry["ep_return"] + reward
            ends = {"length": ep_len, "return": ep_ret, "cum_steps": jnp.full_like(ep_len, cum_steps), "ended": done}
            carry = dict(carry, obs=next_obs.astype(jnp.float32), env_state=env_state, cum_steps=cum_steps,
                         ep_length=jnp.where(done, 0, ep_len), ep_return=jnp.where(done, 0.0, ep_ret))
            traj = {"obs": obs, "action": action, "logprob": logprob, "value": value, "reward": learn_reward,
                    "done": done}
            return carry, (traj, ends)

        carry, (traj, ends) = lax.scan(step, carry, jax.random.split(key, c.num_steps))
        return carry, traj, ends

    def advantages(self, carry, traj):
        """GAE(λ) advantages and λ-returns [T, N], bootstrapped from V(next obs) after the rollout."""
        next_value = state_value(carry["params"], carry["obs"])
        hp = carry["hp"]
        return losses.gae(traj["reward"], traj["value"], traj["done"], next_value, hp["gamma"], hp["gae_lambda"])

    def permutations(self, key):
        """The minibatch order of every epoch: [update_epochs, num_envs * num_steps] indices."""
        keys = jax.random.split(key, self.config.update_epochs)
        return jax.vmap(lambda k: jax.random.permutation(k, self.config.batch_size))(keys)

    def update(self, carry, batch, perms):
        """`update_epochs` epochs of minibatch Adam steps on `batch` (rollout fields [T, N], advantages,
        returns) in the order `perms` [epochs, T*N]; returns (carry, mean statistics of the minibatches).
        Pure: the parity tests feed it fixed rollouts and orders."""
        c, hp = self.config, carry["hp"]
        flat = jax.tree.map(lambda x: x.reshape(c.batch_size, *x.shape[2:]), batch)
        clip = hp["clip_coef"] * self.anneal_fraction(carry) if c.anneal_clip else hp["clip_coef"]
        optimizer = self.optimizer_for(hp, lr_fraction=self.anneal_fraction(carry))
        minibatches = perms.reshape(-1, c.minibatch_size)

        def step(state, idx):
            params, opt_state = state
            mb = jax.tree.map(lambda x: x[idx], flat)
            grads, stats = jax.grad(self.loss, has_aux=True)(params, mb, hp, clip)
            updates, opt_state = optimizer.update(grads, opt_state, params)
            return (jax.tree.map(jnp.add, params, updates), opt_state), stats

        (params, opt_state), stats = lax.scan(step, (carry["params"], carry["opt_state"]), minibatches)
        stats = {k: jnp.mean(v) for k, v in stats.items()} | {"value_mean": jnp.mean(batch["value"])}
        finite = carry["finite"] & jnp.isfinite(stats["loss"]) & common.all_finite(params)
        carry = dict(carry, params=params, opt_state=opt_state, finite=finite, iteration=carry["iteration"] + 1)
        return carry, stats

    def loss(self, params, mb, hp, clip):
        """CleanRL's loss of one minibatch: pg_loss - ent_coef * entropy + vf_coef * v_loss (and stats)."""
        c = self.config
        logits, value = policy_logits(params, mb["obs"]), state_value(params, mb["obs"])
        pg_loss, approx_kl, clip_frac = losses.clipped_surrogate(
            losses.log_prob(logits, mb["action"]), mb["logprob"], mb["advantages"], clip, c.norm_adv)
        v_loss = losses.value_loss(value, mb["value"], mb["returns"], clip, c.clip_vloss)
        entropy = jnp.mean(losses.entropy(logits))
        loss = pg_loss - hp["ent_coef"] * entropy + hp["vf_coef"] * v_loss
        return loss, {"loss": loss, "entropy": entropy, "approx_kl": approx_kl, "clip_frac": clip_frac}

    def anneal_fraction(self, carry):
        """CleanRL's 1 - (iteration - 1) / num_iterations (iteration counted from 1), floored at 0."""
        c = self.config
        if not c.anneal_lr and not c.anneal_clip:
            return jnp.ones((), carry["hp"]["lr"].dtype)
        iterations = max(c.anneal_timesteps // c.batch_size, 1)
        dtype = carry["hp"]["lr"].dtype  # float32 as trained; float64 in the x64 parity checks
        return jnp.maximum(1.0 - carry["iteration"].astype(dtype) / iterations, 0.0)

    def record(self, carry, records, count, rows, ended, n):
        """Write the episodes that ended ([T, N] in (step, env) order) from position `count`: the first
        to reach n into `records`, the rest into the pending queue. Returns (carry, records, count)."""
        flat = jax.tree.map(lambda x: x.reshape(-1), rows)
        ended = ended.reshape(-1)
        position = count + jnp.cumsum(ended.astype(jnp.int32)) - 1
        to_records = jnp.where(ended & (position < n), position, n)
        to_pending = jnp.where(ended & (position >= n), position - n, self.pending_capacity)
        records = {k: v.at[to_records].set(flat[k].astype(v.dtype), mode="drop") for k, v in records.items()}
        pending = {k: v.at[to_pending].set(flat[k].astype(v.dtype), mode="drop") for k, v in carry["pending"].items()}
        count = count + jnp.sum(ended.astype(jnp.int32))
        carry = dict(carry, pending=pending, pending_count=jnp.maximum(count - n, 0))
        return carry, records, count

    @property
    def pending_capacity(self) -> int:
        """The most episodes one rollout can finish beyond a call's n: every step of every env."""
        return self.config.batch_size

    def optimizer_for(self, hp, lr_fraction=1.0):
        """Global-norm clipping then torch's Adam (eps `adam_eps`) at lr * `lr_fraction` (the annealing:
        torch sets the param group's lr once per iteration, so it is a constant within the update)."""
        lr = hp["lr"] * lr_fraction if self.config.anneal_lr else hp["lr"]
        return optax.chain(torch_optim.clip_grad_norm(hp["max_grad_norm"]), torch_optim.adam(lr, eps=hp["adam_eps"]))

    def init_params(self, k_actor, k_critic):
        """Actor and critic as CleanRL's layer_init: orthogonal, output gains 0.01 and 1."""
        return {"actor": networks.mlp_init_orthogonal(k_actor, self.actor_sizes, out_gain=0.01),
                "critic": networks.mlp_init_orthogonal(k_critic, self.critic_sizes, out_gain=1.0)}

    def _init(self, key):
        c = self.config
        key, k_actor, k_critic, k_env = jax.random.split(key, 4)
        params = self.init_params(k_actor, k_critic)
        obs, env_state = jax.vmap(self.env.reset, in_axes=(0, None))(jax.random.split(k_env, c.num_envs),
                                                                     self.env_params)
        zero_i = jnp.zeros((c.num_envs,), jnp.int32)
        return {
            "params": params,
            "opt_state": self.optimizer.init(params),
            "env_state": env_state,
            "obs": obs.astype(jnp.float32),
            "key": key,
            "cum_steps": jnp.zeros((), jnp.int32),
            "iteration": jnp.zeros((), jnp.int32),
            "finite": jnp.array(True),
            "hp": self.hp_values(),
            "ep_length": zero_i,  # the episodes in progress, per env
            "ep_return": jnp.zeros((c.num_envs,), jnp.float32),
            "pending": common.empty_records(self.pending_capacity, extra=EXTRA_RECORDS),
            "pending_count": jnp.zeros((), jnp.int32),
        }

    def _greedy(self, params, obs):
        return jnp.argmax(policy_logits(params, obs), axis=-1)

    def policy_params(self, carry):
        return {"actor": carry["params"]["actor"], "critic": carry["params"]["critic"]}


make_trainer, make_train = base.algorithm_module(Config, PPOTrainer)
