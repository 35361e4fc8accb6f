"""gymlab's agents on real Gymnasium environments (`gymnasium:<id>`), stepped from a Python loop.

A compiled trainer cannot step a Python environment, so here the runs of an experiment are stepped
together from the host, one Gymnasium env per run, while action selection and updates stay jitted
and batched over runs (sharded over host devices, as `batch.BatchedTrainer`). The agent code is the
compiled trainers' own: `HostDQN` / `HostReinforce` subclass them and only replace the environment.

    trainer = hostloop.make_trainer(dqn.Config(), "gymnasium:Acrobot-v1")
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
import numpy as np

from gymlab.agents import base, dqn, reinforce
from gymlab.envs.specs import GYMNASIUM_PREFIX, get_spec
from gymlab.errors import GymlabError

SUPPORTED = "a Box observation of rank 1 (flatten images first) and a Discrete action space"


class UnsupportedEnvironment(GymlabError, ValueError):
    """A Gymnasium environment the host loop cannot train on; the message says what is supported."""


def is_gymnasium(env_id: str) -> bool:
    """Whether `env_id` names a Gymnasium environment (gymnasium:<id>)."""
    return env_id.startswith(GYMNASIUM_PREFIX)


def key_to_seed(key: jax.Array) -> int:
    """A raw uint32[2] PRNG key as the 64-bit integer seed of `env.reset(seed=...)`."""
    hi, lo = (int(x) for x in np.asarray(key, dtype=np.uint32))
    return (hi << 32) | lo


def seed_to_key(seed: int) -> jax.Array:
    """The raw key back from `key_to_seed` (for environments written on gymlab's JAX envs)."""
    return jnp.array([(seed >> 32) & 0xFFFFFFFF, seed & 0xFFFFFFFF], jnp.uint32)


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

    import gymlab.envs  # noqa: F401  (registers gymlab/<id> with Gymnasium)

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
        from gymlab.agents.host_dqn import DQNHostLoop

        return DQNHostLoop(self, devices)


class HostReinforce(reinforce.ReinforceTrainer, _HostTrainer):
    """REINFORCE with baseline on a Gymnasium env: the carry of `ReinforceTrainer`, unchanged."""

    def batched(self, devices=None):
        from gymlab.agents.host_reinforce import ReinforceHostLoop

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


class HostLoop:
    """Base of the batched host loops: carries padded to the device layout of `batch.BatchedTrainer`
    (whose init and sharding it uses), one Gymnasium env per run, kept between chunks."""

    def __init__(self, trainer: _HostTrainer, devices=None):
        from gymlab.agents.batch import BatchedTrainer

        self.trainer = trainer
        self._batch = BatchedTrainer(trainer, devices)
        self._envs: list[Any] = []

    def init(self, keys: jax.Array) -> dict:
        """Carries of len(keys) runs, run r from keys[r] (the compiled trainer's init)."""
        return self._batch.init(keys)

    def policy_params(self, carries: dict) -> dict:
        """The per-run policy params (leading [runs] axis)."""
        return self.trainer.policy_params(carries)

    def compile(self, fn):
        """`fn` of one run, jitted over a leading [runs] axis of every argument and result."""
        return self._batch._sharded(lambda *args: self._batch._per_device(fn, *args))

    def pad(self, carries: dict) -> tuple[dict, int, int]:
        """(carries padded to the device layout, real runs, padded runs)."""
        padded, runs = self._batch._pad(carries)
        return padded, runs, int(jax.tree.leaves(padded)[0].shape[0])

    def envs(self, runs: int) -> list[Any]:
        """One Gymnasium env per run (made once, reset with a seed at every episode start)."""
        while len(self._envs) < runs:
            self._envs.append(self.trainer.make_env())
        return self._envs[:runs]

    def reset(self, env: Any, key: np.ndarray) -> np.ndarray:
        """The first observation of an episode seeded by the raw key `key`, as float32."""
        obs, _ = env.reset(seed=key_to_seed(key))
        return np.asarray(obs, np.float32)

    def step(self, env: Any, action: int) -> tuple[np.ndarray, float, bool, bool]:
        """(obs, reward, terminated, truncated) of one step; truncated only when not terminated."""
        obs, reward, terminated, truncated, _ = env.step(int(action) + self.trainer.info.action_start)
        return np.asarray(obs, np.float32), float(reward), bool(terminated), bool(truncated) and not terminated

    def close(self) -> None:
        """Close the Gymnasium envs."""
        for env in self._envs:
            env.close()
        self._envs = []


def unpad(tree: Any, runs: int) -> Any:
    """The first `runs` entries of every leaf."""
    return jax.tree.map(lambda x: x[:runs], tree)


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


def preset_env(env_id: str) -> str | None:
    """The gymlab id whose presets apply to `env_id`: itself, the id behind gymnasium:<id> when gymlab
    has it, else None (a Gymnasium env gymlab has no preset for: the Config defaults)."""
    from gymlab.envs.specs import SPECS

    name = env_id.removeprefix(GYMNASIUM_PREFIX)
    return name if name in SPECS else None
