"""DQN with experience replay (Mnih et al. 2015, as in the PyTorch DQN tutorial the study follows).

`run_episodes(carry, n)` is one `lax.while_loop` whose body is one environment step and (once the
memory holds `max(batch_size, learning_starts)` transitions) one gradient step on a sampled
mini-batch plus the target update; it stops when n more episodes have finished, each recorded into a
length-n buffer. The environment auto-resets, so episodes continue across calls without seams.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
from jax import lax

from gymlab.agents.core import networks
from gymlab.agents.core import records as common
from gymlab.agents.core import trainer as base
from gymlab.agents.dqn import exploration, losses, replay
from gymlab.agents.dqn.config import Config


def update_flops(config: Config, obs_dim: int, num_actions: int) -> int:
    """Matmul FLOPs of one DQN update: forward of the online and target nets on the batch (and of the
    online net on s' for double_q), and the backward pass of the online net (weight grads of every
    layer, input grads of all but the first)."""
    sizes = (obs_dim, *config.hidden, num_actions)
    fwd = networks.mlp_matmul_flops(sizes, config.batch_size)
    first = networks.mlp_matmul_flops(sizes[:2], config.batch_size)
    return (4 if config.double_q else 3) * fwd + (fwd - first)


class DQNTrainer(base.Trainer):
    """One run of DQN; `run_episodes` is a while_loop of (env step + update) until n episodes end."""

    batch_mode = "map"  # bench/train.py speed, 20 runs: lax.map 77.6 vs vmap 136.6 us per run-step
    record_keys = (*common.RECORD_DTYPES, "epsilon")
    check_params_every_step = False  # True: the params' finiteness checked every step, not at episode ends

    def __init__(self, config: Config, env_id: str):
        super().__init__(config, env_id)
        c = config
        self.sizes = (self.obs_dim, *c.hidden, self.num_actions)
        self.learn_from = max(c.batch_size, c.learning_starts)
        self.optimizer = self.optimizer_for(self.hp_values())  # its init does not depend on the values

    def _run(self, carry, n):
        """The loop: until n more episodes end, one environment step (epsilon-greedy `act`, `env_step`,
        `store` in the replay memory) then one update (`learn_and_record`: sample, `update`, soft target
        update). The methods below come in the order this calls them."""

        def body(state):
            carry, records, done_count = state
            key, k_act, k_env, k_learn = self.step_keys(carry["key"])
            carry, (reward, done, q_sa) = self.env_step(dict(carry, key=key), k_act, k_env)
            carry, row = self.learn_and_record(carry, k_learn, reward, done, q_sa)
            # Entry done_count is rewritten every step of its episode, so it ends holding the row of the
            # step that ended it: no select and no read of the old entry per step.
            records = common.write_record(records, done_count, row)
            return carry, records, done_count + done.astype(jnp.int32)

        records = common.empty_records(n, extra=("epsilon",))
        state = (carry, records, jnp.zeros((), jnp.int32))
        carry, records, _ = lax.while_loop(lambda s: s[2] < n, body, state)
        return carry, records

    def step_keys(self, key):
        """(next carry key, act key, env key, learn key) of one loop iteration, from ONE split: the
        compiled loop and the host loop (agents/host/dqn.py) both draw their keys here."""
        key, k_act, k_env, k_learn = jax.random.split(key, 4)
        return key, k_act, k_env, k_learn

    def act(self, online, obs, cum_steps, k_act, hp):
        """(epsilon-greedy action, Q(obs)) after `cum_steps` env steps; one uniform draw of two numbers
        decides explore-or-not and picks the random action."""
        u = jax.random.uniform(k_act, (2,))
        q = networks.mlp_apply(online, obs)
        random_action = jnp.minimum((u[1] * self.num_actions).astype(jnp.int32), self.num_actions - 1)
        explore = u[0] < self.epsilon(hp, cum_steps)
        return jnp.where(explore, random_action, jnp.argmax(q)).astype(jnp.int32), q

    def epsilon(self, hp, step):
        """Exploration rate after `step` environment steps with the values `hp`."""
        c = self.config
        return exploration.epsilon_at(step, hp["eps_start"], hp["eps_end"], hp["eps_decay"], c.eps_schedule,
                                 c.eps_linear_steps, log_decay=hp["eps_log_decay"])

    def env_step(self, carry, k_act, k_env):
        """Act epsilon-greedily, step the env, store the transition; returns (carry, step outputs)."""
        action, q = self.act(carry["online"], carry["obs"], carry["cum_steps"], k_act, carry["hp"])
        obs, env_state, reward, terminated, truncated, info = self.env.step(
            k_env, carry["env_state"], action, self.env_params
        )
        carry = self.store(carry, carry["obs"], action, reward, info["final_obs"], terminated, truncated)
        carry = dict(carry, env_state=env_state, obs=obs.astype(jnp.float32))
        return carry, (reward, jnp.logical_or(terminated, truncated), q[action])

    def store(self, carry, obs, action, reward, next_obs, terminated, truncated):
        """`carry` with the transition in its memory and one more env step counted."""
        transition = {"obs": obs, "action": action, "reward": reward, "next_obs": next_obs,
                      "terminated": terminated, "truncated": truncated}
        return dict(carry, memory=replay.memory_add(carry["memory"], transition), cum_steps=carry["cum_steps"] + 1)

    def learn_and_record(self, carry, k_learn, reward, done, q_sa):
        """The rest of a loop iteration after the transition is stored (shared with the host loop): one
        update once the memory is large enough, the episode's running sums; returns (carry, row)."""
        learning = carry["memory"]["size"] >= self.learn_from
        # Only the networks go through the cond, so the memory is never copied between branches.
        nets = {k: carry[k] for k in ("online", "target", "opt_state")}

        def learn(nets, key):
            new, loss = self.learn(dict(carry, **nets), key)
            return {k: new[k] for k in nets}, loss

        nets, loss = lax.cond(learning, learn, lambda n, _: (n, jnp.zeros((), jnp.float32)), nets, k_learn)
        carry = dict(carry, **nets)
        # The params' check only where an episode ends: non-finite params stay non-finite (NaN and inf
        # propagate through the update), so the sticky flag is the same in every record and in the carry
        # a call returns (it ends on an episode's end), without a pass over all params every step.
        finite = carry["finite"] & jnp.isfinite(loss)
        if self.check_params_every_step:  # the slow reference path (tests/agents/test_fast_loops.py)
            finite = finite & common.all_finite(carry["online"])
        else:
            finite = lax.cond(done, lambda f, p: f & common.all_finite(p), lambda f, _: f, finite, carry["online"])
        ep = carry["ep"]
        ep = {
            "length": ep["length"] + 1,
            "return": ep["return"] + reward,
            "loss_sum": ep["loss_sum"] + loss,
            "loss_count": ep["loss_count"] + learning.astype(jnp.int32),
            "q_sum": ep["q_sum"] + q_sa,
        }
        row = {
            "length": ep["length"],
            "return": ep["return"],
            "cum_steps": carry["cum_steps"],
            "loss": common.safe_mean(ep["loss_sum"], ep["loss_count"]),
            "value_mean": ep["q_sum"] / ep["length"],
            "finite": finite,
            "epsilon": self.epsilon(carry["hp"], carry["cum_steps"]),
        }
        ep = jax.tree.map(lambda x: jnp.where(done, jnp.zeros_like(x), x), ep)
        return dict(carry, ep=ep, finite=finite), row

    def learn(self, carry, key):
        """One gradient step on a sampled batch, then the target update; returns (carry, loss)."""
        batch = replay.memory_sample(carry["memory"], key, self.config.batch_size,
                                     replacement=self.config.sample_replacement)
        return self.update(carry, batch)

    def update(self, carry, batch):
        """One gradient step on the mini-batch `batch` (memory fields, [batch_size] leading), then the
        target update due at `carry["cum_steps"]`; returns (carry, loss). Pure: parity tests feed it."""
        loss, grads = jax.value_and_grad(self.td_loss)(carry["online"], carry["target"], batch, carry["hp"])
        updates, opt_state = self.optimizer_for(carry["hp"]).update(grads, carry["opt_state"], carry["online"])
        online = jax.tree.map(jnp.add, carry["online"], updates)
        due = carry["cum_steps"] % self.config.target_update_every == 0
        soft = losses.soft_update(carry["target"], online, carry["hp"]["tau"])
        target = jax.tree.map(lambda s, t: jnp.where(due, s, t), soft, carry["target"])
        return dict(carry, online=online, target=target, opt_state=opt_state), loss

    def td_loss(self, online, target, batch, hp=None):
        """Mean TD loss of a mini-batch and the mean Q(s, a) of it."""
        c, hp = self.config, self._hp(hp)
        q = networks.mlp_apply(online, batch["obs"])
        q_sa = jnp.take_along_axis(q, batch["action"][:, None], axis=1)[:, 0]
        q_next_all = networks.mlp_apply(target, batch["next_obs"])
        if c.double_q:
            pick = jnp.argmax(networks.mlp_apply(online, batch["next_obs"]), axis=1)
            q_next = jnp.take_along_axis(q_next_all, pick[:, None], axis=1)[:, 0]
        else:
            q_next = jnp.max(q_next_all, axis=1)
        y = losses.td_target(
            batch["reward"], q_next, batch["terminated"], batch["truncated"], hp["gamma"], c.bootstrap_on_truncation
        )
        err = q_sa - lax.stop_gradient(y)
        per = losses.huber(err) if c.loss == "huber" else 0.5 * err**2
        return jnp.mean(per)

    def _init(self, key):
        key, k_net, k_env = jax.random.split(key, 3)
        online = networks.mlp_init(k_net, self.sizes)
        obs, env_state = self.env.reset(k_env, self.env_params)
        zero_f, zero_i = jnp.zeros((), jnp.float32), jnp.zeros((), jnp.int32)
        return {
            "online": online,
            "target": jax.tree.map(jnp.copy, online),
            "opt_state": self.optimizer.init(online),
            "memory": replay.memory_init(self.config.memory_size, (self.obs_dim,)),
            "env_state": env_state,
            "obs": obs.astype(jnp.float32),
            "key": key,
            "cum_steps": zero_i,
            "finite": jnp.array(True),
            "hp": self.hp_values(),
            # running sums of the episode in progress
            "ep": {"length": zero_i, "return": zero_f, "loss_sum": zero_f, "loss_count": zero_i, "q_sum": zero_f},
        }

    def optimizer_for(self, hp):
        """The optimizer with the numeric values `hp` (traced inside the loop: data, not constants)."""
        c = self.config
        return base.make_optimizer(
            c.optimizer, hp["lr"], lr_end=hp["lr_end"], lr_decay_updates=c.lr_decay_updates, amsgrad=c.amsgrad,
            weight_decay=hp["weight_decay"], clip=c.grad_clip, clip_max=hp["grad_clip_max"],
        )

    def hp_values(self, config=None):
        """The numeric fields, plus ln(eps_decay) taken in float64 (as `exploration.epsilon_at` does)."""
        hp = super().hp_values(config)
        return hp | {"eps_log_decay": np.float32(math.log((config or self.config).eps_decay))}

    def _greedy(self, params, obs):
        return jnp.argmax(networks.mlp_apply(params["q"], obs), axis=-1)

    def policy_params(self, carry):
        return {"q": carry["online"]}


make_trainer, make_train = base.algorithm_module(Config, DQNTrainer)
