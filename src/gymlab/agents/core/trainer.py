"""What every algorithm's trainer shares (DQN, REINFORCE, PPO): the environment, the jitted entry points,
make_train, the optimizers."""

from __future__ import annotations

from typing import Any

import jax
import numpy as np
import optax

from gymlab.agents.core import fields, torch_optim


def make_optimizer(
    name: str, lr, *, lr_end=0.0, lr_decay_updates=0, amsgrad: bool = False, weight_decay=0.0, clip: str = "none",
    clip_max=0.0,
) -> optax.GradientTransformation:
    """The torch.optim optimizer `name` as torch computes it (agents/core/torch_optim.py): "adam"
    (weight_decay as L2 on the gradient), "adamw" (decoupled weight decay) or "sgd" (L2), after optional
    gradient clipping ("value": clip_grad_value_, "norm": clip_grad_norm_, bound `clip_max`), with lr
    falling linearly to `lr_end` over `lr_decay_updates` updates (0: constant). The numbers may be traced
    JAX scalars; `name`, `amsgrad` and `clip` choose the structure."""
    steps = []
    if clip == "value":
        steps.append(torch_optim.clip_grad_value(clip_max))
    elif clip == "norm":
        steps.append(torch_optim.clip_grad_norm(clip_max))
    schedule = torch_optim.linear_lr(lr, lr_end, lr_decay_updates)
    if name == "sgd":
        steps.append(torch_optim.sgd(schedule, weight_decay=weight_decay))
    else:
        steps.append(torch_optim.adam(schedule, weight_decay=weight_decay, amsgrad=amsgrad, decoupled=name == "adamw"))
    return optax.chain(*steps)


class Trainer:
    """One run of one algorithm on one environment; subclasses supply `_init`, `_run`, `_greedy`.

    `batch_mode` tells `batch.BatchedTrainer` how runs share a device: "vmap" or "map" (lax.map),
    chosen by measurement in bench/train.py.
    """

    batch_mode: str = "vmap"
    record_keys: tuple[str, ...] = ()  # the keys of the per-episode records

    def __init__(self, config: Any, env_id: str):
        from gymlab import envs

        self.config = config
        self.env_id = env_id
        self.env, self.env_params = envs.make(env_id)
        self.obs_dim = int(self.env.observation_shape[0])
        self.num_actions = int(self.env.num_actions)
        self.init = jax.jit(self._init)
        self.run_episodes = jax.jit(self._run, static_argnums=1)
        self.greedy_action = jax.jit(self._greedy)

    def hp_values(self, config: Any = None) -> dict[str, np.ndarray]:
        """`carry["hp"]` of `config` (default: the trainer's): its numeric fields as float32 scalars."""
        config = config or self.config
        return {k: np.float32(getattr(config, k)) for k in fields.traced_fields(type(config))}

    def _hp(self, hp: dict | None) -> dict:
        """`hp`, or the trainer's own values when None (for calls outside a carry)."""
        return self.hp_values() if hp is None else hp

    def _init(self, key: jax.Array) -> dict:
        raise NotImplementedError

    def _run(self, carry: dict, n: int) -> tuple[dict, dict]:
        raise NotImplementedError

    def _greedy(self, params: dict, obs: jax.Array) -> jax.Array:
        raise NotImplementedError

    def policy_params(self, carry: dict) -> dict:
        raise NotImplementedError

    def make_train(self, num_episodes: int):
        """train(key) -> (final policy params, records of `num_episodes` episodes), jitted."""

        def train(key):
            carry, records = self._run(self._init(key), num_episodes)
            return self.policy_params(carry), records

        return jax.jit(train)


def algorithm_module(config_cls, trainer_cls):
    """The module-level make_trainer / make_train functions of an algorithm (compiled JAX envs only)."""

    def make_trainer(config, env_id: str) -> Trainer:
        if not isinstance(config, config_cls):
            raise TypeError(f"expected {config_cls.__qualname__}, got {type(config).__qualname__}")
        if env_id.startswith("gymnasium:"):  # routed by agents.get(...).make_trainer (agents/registry.py)
            raise ValueError(f"{env_id} steps in a host loop: "
                             "make its trainer with gymlab.agents.get(...).make_trainer")
        return trainer_cls(config, env_id)

    def make_train(config, env_id: str, num_episodes: int):
        return make_trainer(config, env_id).make_train(num_episodes)

    make_trainer.__doc__ = f"A {trainer_cls.__name__} for `config` on environment `env_id`."
    make_train.__doc__ = "train(key) -> (params, records) over `num_episodes` episodes, jitted."
    return make_trainer, make_train
