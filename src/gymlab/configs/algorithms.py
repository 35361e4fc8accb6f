"""The doors from configs, backends, experiments and evaluation into `gymlab.agents`, `gymlab.envs` and the presets.

Everything the runner, evaluation and rendering need from the other layers goes through these few
functions, so the contract in docs/architecture.md is consumed in one place (and tests can stand in a
small fake algorithm here).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any


def get_algo(name: str) -> Any:
    """The algorithm (`.Config`, `.make_trainer`; agents.registry.Algorithm); ValueError for an unknown name."""
    from gymlab import agents

    return agents.get(name)


def check_env(algo: str, env_id: str) -> None:
    """ValueError (one line) where the registered algorithm `algo` cannot train on `env_id` (PPO on a
    gymnasium:<id> env: no host loop); checked when the config is resolved, before any folder exists."""
    from gymlab import agents

    if algo in agents.ALGORITHMS:
        agents.get(algo).check_env(env_id)


def is_host_loop(trainer: Any) -> bool:
    """Whether `trainer` steps a real Gymnasium env (gymnasium:<id>) in a host loop, not a JAX env."""
    return hasattr(trainer, "batched")


def batched(trainer: Any, block_runs: int | None = None) -> Any:
    """All runs of `trainer` at once: `.init(keys)`, `.run_episodes(carries, n)` (more than `block_runs` runs
    a block at a time: agents/core/batch.py)."""
    from gymlab.agents.core.batch import BatchedTrainer

    if is_host_loop(trainer):  # the host loop batches itself
        return trainer.batched()
    return BatchedTrainer(trainer, block_runs=block_runs)


def run_keys(seed: int, runs: int | Sequence[int]) -> Any:
    """The PRNG keys of runs 0..runs-1 (or of the run indices given), stacked; run i depends on (seed, i) alone."""
    import jax
    import jax.numpy as jnp
    import numpy as np

    from gymlab import agents
    from gymlab.agents.core import keys

    indices = range(runs) if isinstance(runs, int) else runs
    if jax.config.jax_default_prng_impl == "threefry2x32" and not jax.config.jax_random_seed_offset:
        x64 = jax.dtypes.canonicalize_dtype(np.int64) == np.int64
        return jnp.asarray(keys.run_keys(seed, indices, x64))  # the same bits, no program compiled
    return jnp.stack([agents.run_key(seed, i) for i in indices])


def make_env(env_id: str) -> tuple[Any, Any]:
    """The pure JAX environment and its params."""
    from gymlab import envs

    return envs.make(env_id)


def get_preset(algo: str, env_id: str, name: str | None) -> tuple[str, dict[str, Any]]:
    """(the preset's name, its values): agent Config fields, optionally experiment keys (runs, ...).

    `name` None is the presets module's default preset; ValueError for an unknown one.
    """
    import dataclasses

    from gymlab.configs import presets
    from gymlab.envs.specs import is_gymnasium, preset_env

    # gymnasium:Acrobot-v1 takes gymlab's Acrobot-v1 presets; an env without any (CartPole-v1, most
    # Gymnasium envs) trains with the Config defaults unless a preset is named
    if name == "default":  # the name returned below for the Config defaults (config.yaml, sweep cells)
        return "default", {}
    base_id = preset_env(env_id) if is_gymnasium(env_id) else env_id
    if base_id is None or not presets.has_presets(algo, base_id):
        if name is not None:
            raise ValueError(f"no presets for {algo} on {env_id}; set values with --set or --config")
        return "default", {}
    env_id = base_id
    name = name or presets.default_preset(algo, env_id)
    if name is None:  # presets exist, but no "study" (PPO): the Config defaults, as without presets
        return "default", {}

    preset = presets.get_preset(algo, env_id, name)
    values = dict(preset) if isinstance(preset, dict) else dataclasses.asdict(preset)
    return name, {**presets.experiment_values(algo, env_id, name), **values}
