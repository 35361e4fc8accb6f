"""A PyTorch reference of gymlab's algorithms, to check gymlab against the study's own stack.

DQN is the PyTorch DQN tutorial's loop (`reference.dqn`), REINFORCE with baseline is gymlab's `study`
definition written in plain PyTorch (`reference.reinforce`), PPO is CleanRL's ppo.py (`reference.ppo`);
all train on Gymnasium's own envs. Needs the optional extra `gymlab[reference]` (torch). gymlab's core
never imports this package: only `gymlab validate --reference pytorch` (lazily) and the parity tests do.

    from gymlab import reference
    records, params = reference.train_run("dqn", config, "CartPole-v0", episodes=600, seed=7)
"""

from __future__ import annotations

from typing import Any

from gymlab.errors import GymlabError

ALGORITHMS = ("dqn", "reinforce", "ppo")


def require_torch() -> Any:
    """The torch module; a GymlabError saying how to install it when it is missing."""
    try:
        import torch
    except ImportError:
        raise GymlabError("the PyTorch reference needs torch: pip install -e \".[reference]\"") from None
    return torch


def module(algo: str) -> Any:
    """The reference module of `algo` (one of ALGORITHMS); ValueError for anything else."""
    if algo not in ALGORITHMS:
        raise ValueError(f"no PyTorch reference of {algo!r}; known: {', '.join(ALGORITHMS)}")
    require_torch()
    import importlib

    return importlib.import_module(f"gymlab.reference.{algo}")


def check_config(algo: str, config: Any) -> None:
    """ValueError naming the first option of gymlab's `config` that the reference does not implement."""
    module(algo).check_supported(config)


def train_run(algo: str, config: Any, env_id: str, episodes: int, seed: int) -> tuple[dict, dict]:
    """One reference run of `episodes` episodes on gymnasium.make(env_id), seeded by `seed` alone:
    (records {key: np.ndarray [episodes]} with gymlab's record keys, params in gymlab's layout)."""
    return module(algo).train(config, env_id, episodes, seed)
