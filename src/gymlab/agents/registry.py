"""The algorithms by name, and the one place that routes `gymnasium:<id>` envs to the host loop.

Routing lives here, above the algorithms' packages and `host`, so none of them imports a module that
imports it back. Only `make_trainer` / `make_train` import JAX; `get(name).Config` does not.
"""

from __future__ import annotations

import dataclasses
import importlib
from types import ModuleType
from typing import Any

from gymlab.errors import did_you_mean

ALGORITHMS = ("dqn", "reinforce", "ppo")
HOST_LOOP = ("dqn", "reinforce")  # the algorithms agents/host/ steps on gymnasium:<id> envs (one env per run)


@dataclasses.dataclass(frozen=True)
class Algorithm:
    """One algorithm: its `Config` dataclass, and trainers on compiled or (gymnasium:<id>) host-loop envs."""

    name: str
    Config: type

    @property
    def module(self) -> ModuleType:
        """The JAX module (`gymlab.agents.<name>.loop`): the trainer, make_trainer."""
        return importlib.import_module(f"gymlab.agents.{self.name}.loop")

    @property
    def presets_module(self) -> ModuleType | None:
        """`gymlab.agents.<name>.presets` (PRESETS, EXPERIMENT) where the package keeps its own presets."""
        try:
            return importlib.import_module(f"gymlab.agents.{self.name}.presets")
        except ModuleNotFoundError as e:
            if e.name != f"gymlab.agents.{self.name}.presets":
                raise
            return None

    def check_env(self, env_id: str) -> None:
        """ValueError (one line) where this algorithm cannot train on `env_id`: a gymnasium:<id> env
        without a host loop for it (PPO steps num_envs envs per run inside the compiled program)."""
        from gymlab.envs.specs import is_gymnasium

        if is_gymnasium(env_id) and self.name not in HOST_LOOP:
            raise ValueError(f"{self.name} has no host loop for {env_id}: gymnasium:<id> envs train with "
                             f"{' or '.join(HOST_LOOP)}; {self.name} trains on gymlab's compiled envs")

    def make_trainer(self, config: Any, env_id: str) -> Any:
        """The trainer of `config` on `env_id`: compiled, or a host loop for gymnasium:<id>."""
        from gymlab.envs.specs import is_gymnasium

        self.check_env(env_id)
        if is_gymnasium(env_id):
            from gymlab.agents.host import trainers as host_trainers

            return host_trainers.make_trainer(config, env_id)
        return self.module.make_trainer(config, env_id)

    def make_train(self, config: Any, env_id: str, num_episodes: int) -> Any:
        """train(key) -> (params, records) over `num_episodes` episodes."""
        return self.make_trainer(config, env_id).make_train(num_episodes)


def get(name: str) -> Algorithm:
    """The algorithm `name` (one of ALGORITHMS); ValueError naming the known ones."""
    if name not in ALGORITHMS:
        raise ValueError(f"unknown algorithm {name!r}{did_you_mean(name, ALGORITHMS)}")
    config_module = importlib.import_module(f"gymlab.agents.{name}.config")
    return Algorithm(name, config_module.Config)
