"""Greedy evaluation and rollouts of a results folder's final parameters on the pure JAX environment.

Each episode is one compiled `lax.scan` over the environment's time limit (steps after the episode's
end are masked), vmapped over episodes and over runs. Episode keys of run r come from (seed, r) alone.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from gymlab.configs import algorithms
from gymlab.configs.experiment import ExperimentConfig
from gymlab.errors import ExperimentError
from gymlab.store import results
from gymlab.store import trees as _trees


def load_policy(path: str | Path) -> tuple[Any, list[Any], dict]:
    """(trainer, the final policy params of every run as the trainer's pytrees, the folder's config)."""
    import jax

    res = results.load(path)
    config = res.config
    try:
        typed = ExperimentConfig.from_dict(config)
        trainer = algorithms.get_algo(typed.algo).make_trainer(typed.agent, typed.env)
    except (KeyError, TypeError) as e:
        raise ExperimentError(f"{path}/config.yaml is not a complete experiment config ({e})") from None
    template = jax.eval_shape(lambda k: trainer.policy_params(trainer.init(k)), jax.random.PRNGKey(0))
    params = [
        _trees.restore_like(template, results.load_params_flat(path, run), str(results.params_path(path, run)))
        for run in range(int(config["runs"]))
    ]
    return trainer, params, config


def check_run(run: int, params: list[Any]) -> None:
    """ValueError unless `run` indexes one of the folder's runs."""
    if not 0 <= run < len(params):
        raise ValueError(f"run must be in [0, {len(params) - 1}], got {run}")


def episode_fn(trainer: Any, env_id: str):
    """episode(params, key) -> (states before each step, states after, alive[t], reward[t]), jittable."""
    import jax
    import jax.numpy as jnp

    env, env_params = algorithms.make_env(env_id)
    steps = int(env_params.max_steps_in_episode)

    def episode(params, key):
        key_reset, key_steps = jax.random.split(key)
        obs, state = env.reset(key_reset, env_params)

        def step(carry, k):
            obs, state, done = carry
            action = trainer.greedy_action(params, obs)
            next_obs, next_state, reward, terminated, truncated, _ = env.step_env(k, state, action, env_params)
            alive = jnp.logical_not(done)
            done = done | terminated | truncated
            return (next_obs, next_state, done), (state, next_state, alive, jnp.where(alive, reward, 0.0))

        _, out = jax.lax.scan(step, (obs, state, jnp.array(False)), jax.random.split(key_steps, steps))
        return out

    return episode


def evaluate(path: str | Path, episodes: int = 100, seed: int = 0) -> pd.DataFrame:
    """One row per run: mean/std/min/max length and mean return over `episodes` greedy episodes."""
    import jax
    import jax.numpy as jnp

    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    trainer, params, config = load_policy(path)
    if algorithms.is_host_loop(trainer):  # gymnasium:<id>: a real Gymnasium env
        from gymlab.evaluation import host_eval

        lengths, returns = host_eval.lengths_returns(trainer, params, episodes, seed)
        return _table(lengths, returns)
    episode = episode_fn(trainer, config["env"])

    def lengths_returns(p, key):
        _, _, alive, rewards = episode(p, key)
        return alive.sum(), rewards.sum()

    runs = len(params)
    keys = jnp.stack([jax.random.split(jax.random.fold_in(jax.random.PRNGKey(seed), r), episodes) for r in range(runs)])
    stacked = jax.tree.map(lambda *xs: np.stack(xs), *params)
    per_run = jax.vmap(jax.vmap(lengths_returns, in_axes=(None, 0)), in_axes=(0, 0))
    lengths, returns = (np.asarray(a, np.float64) for a in jax.device_get(jax.jit(per_run)(stacked, keys)))
    return _table(lengths, returns)


def _table(lengths: np.ndarray, returns: np.ndarray) -> pd.DataFrame:
    """The per-run table of greedy episode lengths and returns, arrays [runs, episodes]."""
    return pd.DataFrame({
        "run": np.arange(len(lengths)),
        "mean_length": lengths.mean(axis=1),
        "std_length": lengths.std(axis=1),
        "min_length": lengths.min(axis=1).astype(np.int64),
        "max_length": lengths.max(axis=1).astype(np.int64),
        "mean_return": returns.mean(axis=1),
    })


def rollout_states(path: str | Path, run: int, seed: int = 0, policy: tuple | None = None) -> tuple[str, list[Any]]:
    """(env id, the JAX states of one greedy episode of `run`, first to last)."""
    import jax

    trainer, params, config = policy or load_policy(path)
    check_run(run, params)
    key = jax.random.fold_in(jax.random.PRNGKey(seed), run)
    before, after, alive, _ = jax.device_get(jax.jit(episode_fn(trainer, config["env"]))(params[run], key))
    n = int(np.asarray(alive).sum())
    pick = lambda tree, t: jax.tree.map(lambda x: x[t], tree)  # noqa: E731
    return config["env"], [pick(before, 0)] + [pick(after, t) for t in range(n)]
