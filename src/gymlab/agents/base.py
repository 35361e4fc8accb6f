"""What both trainers share: the environment, the jitted entry points, make_train, the optimizers."""

from __future__ import annotations

import dataclasses
import typing
from typing import Any

import jax
import numpy as np
import optax


def numeric_fields(config_cls) -> tuple[str, ...]:
    """The float fields of a Config: they travel as per-run data (`carry["hp"]`), so runs with other
    values share one compiled program; every other field is structural (static, part of the program)."""
    hints = typing.get_type_hints(config_cls)
    return tuple(f.name for f in dataclasses.fields(config_cls) if hints[f.name] is float)


def make_optimizer(
    name: str, lr: float, *, lr_end: float = 0.0, lr_decay_updates: int = 0, amsgrad: bool = False, weight_decay: float = 0.0, clip: str = "none",
    clip_max: float = 0.0,
) -> optax.GradientTransformation:
    """An optax optimizer: "adam", "adamw" (PyTorch's decoupled weight decay) or "sgd", with
    optional per-element value clipping ("value", PyTorch clip_grad_value_) or global-norm clipping,
    and optionally lr falling linearly to `lr_end` over `lr_decay_updates` updates."""
    steps = []
    if clip == "value":
        steps.append(optax.clip(clip_max))
    elif clip == "norm":
        steps.append(optax.clip_by_global_norm(clip_max))
    if name == "sgd":
        steps.append(optax.identity())
    else:
        steps.append(optax.scale_by_amsgrad() if amsgrad else optax.scale_by_adam())
        if name == "adamw":
            steps.append(optax.add_decayed_weights(weight_decay))
    if lr_decay_updates > 0:
        schedule = optax.linear_schedule(lr, lr_end, lr_decay_updates)
        steps.append(optax.scale_by_schedule(lambda count: -schedule(count)))
    else:
        steps.append(optax.scale(-lr))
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
        return {k: np.float32(getattr(config, k)) for k in numeric_fields(type(config))}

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
    """The module-level make_trainer / make_train functions of an algorithm."""

    def make_trainer(config, env_id: str) -> Trainer:
        if not isinstance(config, config_cls):
            raise TypeError(f"expected {config_cls.__qualname__}, got {type(config).__qualname__}")
        if env_id.startswith("gymnasium:"):  # a real Gymnasium env: the same agent in a host loop
            from gymlab.agents import hostloop

            return hostloop.make_trainer(config, env_id)
        return trainer_cls(config, env_id)

    def make_train(config, env_id: str, num_episodes: int):
        return make_trainer(config, env_id).make_train(num_episodes)

    make_trainer.__doc__ = f"A {trainer_cls.__name__} for `config` on environment `env_id`."
    make_train.__doc__ = "train(key) -> (params, records) over `num_episodes` episodes, jitted."
    return make_trainer, make_train
