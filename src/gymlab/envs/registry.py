"""`make(env_id)` for the JAX envs and the registration of the Gymnasium classes.

Registration names entry points as "module:Class" strings, so it imports neither JAX nor the classes;
Gymnasium imports a class (NumPy only) when `gymnasium.make` first asks for it. `register_on_import`
registers as soon as Gymnasium is imported, so `import gymlab` itself need not import Gymnasium.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys
from typing import Any

from gymlab.envs.specs import get_spec
from gymlab.errors import did_you_mean

_JAX_ENVS = {  # env id -> (module, env class, params class), imported on first `make`
    "CartPole-v0": ("gymlab.envs.cartpole", "CartPole", "EnvParams"),
    "CartPole-v1": ("gymlab.envs.cartpole", "CartPole", "EnvParams"),
    "Acrobot-v1": ("gymlab.envs.acrobot", "Acrobot", "EnvParams"),
}

GYMNASIUM_ENTRY_POINTS = {
    "CartPole-v0": "gymlab.envs.gym_cartpole:CartPoleEnv",
    "CartPole-v1": "gymlab.envs.gym_cartpole:CartPoleEnv",
    "Acrobot-v1": "gymlab.envs.gym_acrobot:AcrobotEnv",
}


def make(env_id: str, **param_overrides: Any) -> tuple[Any, Any]:
    """The JAX env and its params for `env_id`; keyword arguments replace fields of the params."""
    if env_id not in _JAX_ENVS:
        raise ValueError(f"unknown environment {env_id!r}{did_you_mean(env_id, list(_JAX_ENVS))}")
    spec = get_spec(env_id)
    module_name, env_name, params_name = _JAX_ENVS[env_id]
    module = importlib.import_module(module_name)
    fields = {"max_steps_in_episode": spec.max_episode_steps, **param_overrides}
    return getattr(module, env_name)(), getattr(module, params_name)(**fields)


def register_gymnasium() -> None:
    """Register `gymlab/<id>` for every env with Gymnasium (idempotent)."""
    import gymnasium

    for env_id, entry_point in GYMNASIUM_ENTRY_POINTS.items():
        name = f"gymlab/{env_id}"
        if name in gymnasium.registry:
            continue
        spec = get_spec(env_id)
        gymnasium.register(
            id=name,
            entry_point=entry_point,
            max_episode_steps=spec.max_episode_steps,
            reward_threshold=spec.reward_threshold,
        )


def register_on_import() -> None:
    """Register now if Gymnasium is imported, else right after its import finishes (a one-shot import hook)."""
    if "gymnasium" in sys.modules:
        register_gymnasium()
    elif not any(isinstance(f, _RegisterAfterImport) for f in sys.meta_path):
        sys.meta_path.insert(0, _RegisterAfterImport())


class _RegisterAfterImport(importlib.abc.MetaPathFinder):
    """Finds `gymnasium` through the other finders and registers gymlab's envs once it has executed."""

    def find_spec(self, name, path=None, target=None):
        if name != "gymnasium":
            return None
        sys.meta_path.remove(self)
        spec = importlib.util.find_spec(name)
        if spec is None or spec.loader is None:
            return spec
        exec_module = spec.loader.exec_module

        def exec_then_register(module):
            exec_module(module)
            register_gymnasium()

        spec.loader.exec_module = exec_then_register
        return spec
