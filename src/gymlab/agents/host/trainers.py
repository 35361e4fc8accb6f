"""gymlab's agents on real Gymnasium environments (`gymnasium:<id>`), stepped from a Python loop.

A compiled trainer cannot step a Python environment, so here the runs of an experiment are stepped
together from the host, one Gymnasium env per run, while action selection and updates stay jitted
and batched over runs (sharded over host devices, as `batch.BatchedTrainer`). The agent code is the
compiled trainers' own: `HostDQN` / `HostReinforce` subclass them and only replace the environment.

    trainer = trainers.make_trainer(dqn.Config(), "gymnasium:Acrobot-v1")
    batch = trainer.batched()                      # .init(keys), .run_episodes(carries, n)

Determinism without saving the Python env: every episode starts with `env.reset(seed=...)`, the seed
being the raw uint32[2] PRNG key that the compiled path would give its own reset (`key_to_seed`), held
in the carry. Chunks end at episode boundaries, so carries are plain arrays and resume is exact.
Time limits come from Gymnasium's TimeLimit; `truncated` is kept apart from `terminated` as in the
compiled path (a step that does both counts as terminated).
"""

from __future__ import annotations

import dataclasses
import warnings
from typing import Any

import jax
import jax.numpy as jnp

from gymlab.agents.core import trainer as base
from gymlab.agents.dqn import loop as dqn
from gymlab.agents.host.batch import key_to_seed, seed_to_key  # noqa: F401  (re-exported)
from gymlab.agents.reinforce import loop as reinforce
from gymlab.envs.specs import GYMNASIUM_PREFIX, get_spec, is_gymnasium, preset_env  # noqa: F401
from gymlab.errors import GymlabError

SUPPORTED = "a Box observation of rank 1 (flatten images first) and a Discrete action space"


class UnsupportedEnvironment(GymlabError, ValueError):
    """A Gymnasium environment the host loop cannot train on; the message says what is supported."""


@dataclasses.dataclass(frozen=True)
class EnvInfo:
    """What the agents need to know of a Gymnasium environment."""

    id: str  # the Gymnasium id, without the prefix
    obs_dim: int
    num_actions: int
    action_start: int  # Discrete(n, start): env action = agent action + start
    max_steps_in_episode: int


def make_env(name: str, **kwargs: Any) -> Any:
    """`gymnasium.make(name, **kwargs)`; UnsupportedEnvironment (one line) if it cannot be made."""
    import gymnasium

    import gymlab  # noqa: F401  (registers gymlab/<id> with Gymnasium)

    try:
        with warnings.catch_warnings():  # the study asks for CartPole-v0 on purpose: no "out of date" notice
            warnings.filterwarnings("ignore", message=".*is out of date", category=DeprecationWarning)
            return gymnasium.make(name, **kwargs)
    except (gymnasium.error.Error, ImportError, ModuleNotFoundError) as e:
        raise UnsupportedEnvironment(f"cannot make Gymnasium environment {name!r}: {str(e).splitlines()[0]}") from None


def probe(env_id: str) -> EnvInfo:
    """The EnvInfo of gymnasium:<id>, or UnsupportedEnvironment naming what is supported."""
    from gymnasium import spaces

    spec = get_spec(env_id)  # ValueError for an unknown id or one without a time limit
    name = env_id.removeprefix(GYMNASIUM_PREFIX)
    env = make_env(name)
    try:
        obs_space, act_space = env.observation_space, env.action_space
    finally:
        env.close()
    if not isinstance(act_space, spaces.Discrete):
        raise UnsupportedEnvironment(f"{name} has a {type(act_space).__name__} action space; supported: {SUPPORTED}")
    if not isinstance(obs_space, spaces.Box) or len(obs_space.shape) != 1:
        shape = f" of shape {obs_space.shape}" if isinstance(obs_space, spaces.Box) else ""
        raise UnsupportedEnvironment(
            f"{name} has a {type(obs_space).__name__} observation{shape}; supported: {SUPPORTED}"
        )
    return EnvInfo(name, int(obs_space.shape[0]), int(act_space.n), int(act_space.start), spec.max_episode_steps)


@dataclasses.dataclass(frozen=True)
class _Params:
    """Stands in for the JAX env's params: the time limit is all the trainers read."""

    max_steps_in_episode: int


class _ResetKeyEnv:
    """Stands in for the JAX env in the trainers' `_init`: its "state" is the key of the next reset."""

    def __init__(self, obs_dim: int):
        self.obs_dim = obs_dim

    def reset(self, key, params):
        return jnp.zeros((self.obs_dim,), jnp.float32), key


class _HostTrainer(base.Trainer):
    """Sits between a compiled trainer class and `base.Trainer` (cooperative __init__): the same
    agent, its environment a Gymnasium one stepped by a host loop instead of gymlab's JAX env."""

    def __init__(self, config: Any, env_id: str):
        self.config = config
        self.env_id = env_id
        self.info = probe(env_id)
        self.obs_dim, self.num_actions = self.info.obs_dim, self.info.num_actions
        self.env, self.env_params = _ResetKeyEnv(self.obs_dim), _Params(self.info.max_steps_in_episode)
        self.init = jax.jit(self._init)
        self.greedy_action = jax.jit(self._greedy)
        self._single = None  # the batched loop behind the one-run `run_episodes`

    def make_env(self, **kwargs: Any) -> Any:
        """A fresh Gymnasium env of this trainer's id (kwargs to gymnasium.make, e.g. render_mode)."""
        return make_env(self.info.id, **kwargs)

    def batched(self, devices=None) -> Any:
        """The batched host loop over runs: `.init(keys)`, `.run_episodes(carries, n)`."""
        raise NotImplementedError

    def run_episodes(self, carry: dict, n: int) -> tuple[dict, dict]:
        """ONE run's next n episodes (the batched loop with one run)."""
        if self._single is None:
            self._single = self.batched()
        one = jax.tree.map(lambda x: x[None], carry)
        carries, records = self._single.run_episodes(one, n)
        return jax.tree.map(lambda x: x[0], carries), jax.tree.map(lambda x: x[0], records)

    def make_train(self, num_episodes: int):
        """train(key) -> (params, records); a host loop, so not jittable."""

        def train(key):
            carry, records = self.run_episodes(self.init(key), num_episodes)
            return self.policy_params(carry), records

        return train


class HostDQN(dqn.DQNTrainer, _HostTrainer):
    """DQN on a Gymnasium env: the carry of `DQNTrainer` whose `env_state` is the next reset's key."""

    def batched(self, devices=None):
        from gymlab.agents.host.dqn import DQNHostLoop

        return DQNHostLoop(self, devices)


class HostReinforce(reinforce.ReinforceTrainer, _HostTrainer):
    """REINFORCE with baseline on a Gymnasium env: the carry of `ReinforceTrainer`, unchanged."""

    def batched(self, devices=None):
        from gymlab.agents.host.reinforce import ReinforceHostLoop

        return ReinforceHostLoop(self, devices)

    def rollout(self, policy, key):
        """The episode the host loop played (set by `episode_update` while it traces)."""
        return self._fed_episode

    def episode_update(self, carry: dict, traj: tuple) -> tuple[dict, dict]:
        """The compiled trainer's own per-episode step (key split, update, record) on a played episode."""
        self._fed_episode = traj
        try:
            carry, records = reinforce.ReinforceTrainer._run(self, carry, 1)
        finally:
            del self._fed_episode
        return carry, jax.tree.map(lambda x: x[0], records)


_HOST_CLASSES = {dqn.Config: HostDQN, reinforce.Config: HostReinforce}


def make_trainer(config: Any, env_id: str) -> _HostTrainer:
    """The host-loop trainer of `config` (dqn.Config or reinforce.Config) on gymnasium:<id>."""
    if not is_gymnasium(env_id):
        raise ValueError(f"host-loop environments are named {GYMNASIUM_PREFIX}<id>, got {env_id!r}")
    try:
        cls = _HOST_CLASSES[type(config)]
    except KeyError:
        raise TypeError(f"expected dqn.Config or reinforce.Config, got {type(config).__qualname__}") from None
    return cls(config, env_id)
