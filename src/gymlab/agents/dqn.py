"""DQN with experience replay (Mnih et al. 2015, as in the PyTorch DQN tutorial the study follows).

`run_episodes(carry, n)` is one `lax.while_loop` whose body is one environment step and (once the
memory holds `max(batch_size, learning_starts)` transitions) one gradient step on a sampled
mini-batch plus the target update; it stops when n more episodes have finished, each recorded into a
length-n buffer. The environment auto-resets, so episodes continue across calls without seams.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
from jax import lax

from gymlab.agents import base, common, losses, networks, replay
from gymlab.agents.common import hp


@dataclasses.dataclass(frozen=True)
class Config:
    """Hyperparameters of DQN; defaults are the study's CartPole-v0 values (PyTorch tutorial elsewhere)."""

    gamma: float = hp(1.0, "discount factor gamma in [0, 1] (the study uses 1)")
    lr: float = hp(1e-4, "learning rate of the Q-network optimizer")
    lr_decay_updates: int = hp(0, "updates over which lr falls linearly to lr_end (0: constant lr)")
    lr_end: float = hp(0.0, "final learning rate of the linear decay (with lr_decay_updates > 0)")
    hidden: tuple[int, ...] = hp((64, 64), "hidden layer widths of the Q-network")
    batch_size: int = hp(128, "transitions per sampled mini-batch; one gradient step per env step")
    memory_size: int = hp(10_000, "capacity of the circular replay memory")
    learning_starts: int = hp(0, "no updates before the memory holds max(batch_size, this) transitions")
    tau: float = hp(0.005, "soft target update rate in (0, 1]: theta' <- tau theta + (1 - tau) theta'")
    target_update_every: int = hp(1, "env steps between target updates (1 with tau < 1: soft; N with tau 1: hard)")
    eps_start: float = hp(0.9, "initial exploration rate epsilon")
    eps_end: float = hp(0.05, "final exploration rate")
    eps_schedule: str = hp("exponential", "exponential: eps_start * eps_decay^step floored at eps_end; or linear")
    eps_decay: float = hp(0.999, "per-env-step factor of the exponential schedule, in (0, 1]")
    eps_linear_steps: int = hp(10_000, "env steps of the linear schedule from eps_start to eps_end")
    loss: str = hp("huber", "TD loss: huber (PyTorch SmoothL1Loss, beta 1) or mse")
    optimizer: str = hp("adamw", "optimizer: adamw (PyTorch AdamW), adam or sgd")
    amsgrad: bool = hp(True, "AMSGrad variant of adam/adamw, as the tutorial")
    weight_decay: float = hp(0.01, "adamw decoupled weight decay (PyTorch's default 0.01)")
    grad_clip: str = hp("value", "gradient clipping: value (per element, the tutorial's), norm (global) or none")
    grad_clip_max: float = hp(100.0, "bound of the gradient clipping")
    double_q: bool = hp(False, "Double DQN (van Hasselt 2016): the online net picks a', the target net values it")
    bootstrap_on_truncation: bool = hp(
        True, "bootstrap from Q(s') at time-limit truncation (only true termination stops it); False: stop at both"
    )

    def __post_init__(self):
        common.check_unit("gamma", self.gamma)
        common.check_positive("lr", self.lr)
        common.require(self.lr_decay_updates >= 0, f"lr_decay_updates must be >= 0, got {self.lr_decay_updates}")
        common.require(0 <= self.lr_end <= self.lr, f"lr_end must be in [0, lr], got {self.lr_end!r}")
        common.check_hidden("hidden", self.hidden)
        common.check_positive("batch_size", self.batch_size)
        common.check_positive("memory_size", self.memory_size)
        common.require(
            self.batch_size <= self.memory_size,
            f"batch_size must be <= memory_size ({self.memory_size}), got {self.batch_size}",
        )
        common.require(self.learning_starts >= 0, f"learning_starts must be >= 0, got {self.learning_starts}")
        common.require(0.0 < self.tau <= 1.0, f"tau must be in (0, 1], got {self.tau!r}")
        common.check_positive("target_update_every", self.target_update_every)
        common.check_unit("eps_start", self.eps_start)
        common.check_unit("eps_end", self.eps_end)
        common.check_choice("eps_schedule", self.eps_schedule, ("exponential", "linear"))
        common.require(0.0 < self.eps_decay <= 1.0, f"eps_decay must be in (0, 1], got {self.eps_decay!r}")
        common.check_positive("eps_linear_steps", self.eps_linear_steps)
        common.check_choice("loss", self.loss, ("huber", "mse"))
        common.check_choice("optimizer", self.optimizer, ("adamw", "adam", "sgd"))
        common.require(self.weight_decay >= 0, f"weight_decay must be >= 0, got {self.weight_decay!r}")
        common.check_choice("grad_clip", self.grad_clip, ("value", "norm", "none"))
        common.check_positive("grad_clip_max", self.grad_clip_max)

    def epsilon(self, step):
        """Exploration rate after `step` environment steps."""
        return replay.epsilon_at(
            step, self.eps_start, self.eps_end, self.eps_decay, self.eps_schedule, self.eps_linear_steps
        )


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
        self.optimizer = base.make_optimizer(
            c.optimizer, c.lr, lr_end=c.lr_end, lr_decay_updates=c.lr_decay_updates, amsgrad=c.amsgrad, weight_decay=c.weight_decay, clip=c.grad_clip,
            clip_max=c.grad_clip_max,
        )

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
            # running sums of the episode in progress
            "ep": {"length": zero_i, "return": zero_f, "loss_sum": zero_f, "loss_count": zero_i, "q_sum": zero_f},
        }

    def td_loss(self, online, target, batch):
        """Mean TD loss of a mini-batch and the mean Q(s, a) of it."""
        c = self.config
        q = networks.mlp_apply(online, batch["obs"])
        q_sa = jnp.take_along_axis(q, batch["action"][:, None], axis=1)[:, 0]
        q_next_all = networks.mlp_apply(target, batch["next_obs"])
        if c.double_q:
            pick = jnp.argmax(networks.mlp_apply(online, batch["next_obs"]), axis=1)
            q_next = jnp.take_along_axis(q_next_all, pick[:, None], axis=1)[:, 0]
        else:
            q_next = jnp.max(q_next_all, axis=1)
        y = losses.td_target(
            batch["reward"], q_next, batch["terminated"], batch["truncated"], c.gamma, c.bootstrap_on_truncation
        )
        err = q_sa - lax.stop_gradient(y)
        per = losses.huber(err) if c.loss == "huber" else 0.5 * err**2
        return jnp.mean(per)

    def learn(self, carry, key):
        """One gradient step on a sampled batch, then the target update; returns (carry, loss)."""
        batch = replay.memory_sample(carry["memory"], key, self.config.batch_size)
        loss, grads = jax.value_and_grad(self.td_loss)(carry["online"], carry["target"], batch)
        updates, opt_state = self.optimizer.update(grads, carry["opt_state"], carry["online"])
        online = jax.tree.map(jnp.add, carry["online"], updates)
        due = carry["cum_steps"] % self.config.target_update_every == 0
        soft = losses.soft_update(carry["target"], online, self.config.tau)
        target = jax.tree.map(lambda s, t: jnp.where(due, s, t), soft, carry["target"])
        return dict(carry, online=online, target=target, opt_state=opt_state), loss

    def step_keys(self, key):
        """(next carry key, act key, env key, learn key) of one loop iteration, from ONE split: the
        compiled loop and the host loop (host_dqn.py) both draw their keys here."""
        key, k_act, k_env, k_learn = jax.random.split(key, 4)
        return key, k_act, k_env, k_learn

    def act(self, online, obs, cum_steps, k_act):
        """(epsilon-greedy action, Q(obs)) after `cum_steps` env steps; one uniform draw of two numbers
        decides explore-or-not and picks the random action."""
        u = jax.random.uniform(k_act, (2,))
        q = networks.mlp_apply(online, obs)
        random_action = jnp.minimum((u[1] * self.num_actions).astype(jnp.int32), self.num_actions - 1)
        explore = u[0] < self.config.epsilon(cum_steps)
        return jnp.where(explore, random_action, jnp.argmax(q)).astype(jnp.int32), q

    def env_step(self, carry, k_act, k_env):
        """Act epsilon-greedily, step the env, store the transition; returns (carry, step outputs)."""
        action, q = self.act(carry["online"], carry["obs"], carry["cum_steps"], k_act)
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
        c = self.config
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
            "epsilon": c.epsilon(carry["cum_steps"]),
        }
        ep = jax.tree.map(lambda x: jnp.where(done, jnp.zeros_like(x), x), ep)
        return dict(carry, ep=ep, finite=finite), row

    def _run(self, carry, n):
        def body(state):
            carry, records, done_count = state
            key, k_act, k_env, k_learn = self.step_keys(carry["key"])
            carry, (reward, done, q_sa) = self.env_step(dict(carry, key=key), k_act, k_env)
            carry, row = self.learn_and_record(carry, k_learn, reward, done, q_sa)
            records = common.write_record(records, done_count, row, done)
            return carry, records, done_count + done.astype(jnp.int32)

        records = common.empty_records(n, extra=("epsilon",))
        state = (carry, records, jnp.zeros((), jnp.int32))
        carry, records, _ = lax.while_loop(lambda s: s[2] < n, body, state)
        return carry, records

    def _greedy(self, params, obs):
        return jnp.argmax(networks.mlp_apply(params["q"], obs), axis=-1)

    def policy_params(self, carry):
        return {"q": carry["online"]}


make_trainer, make_train = base.algorithm_module(Config, DQNTrainer)
