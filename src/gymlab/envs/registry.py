"""`make(env_id)` for the JAX envs and the registration of the Gymnasium classes."""

from __future__ import annotations

from typing import Any

from gymlab.envs import acrobot, cartpole
from gymlab.envs.core import Environment
from gymlab.envs.specs import get_spec

_JAX_ENVS = {
    "CartPole-v0": (cartpole.CartPole, cartpole.EnvParams),
    "CartPole-v1": (cartpole.CartPole, cartpole.EnvParams),
    "Acrobot-v1": (acrobot.Acrobot, acrobot.EnvParams),
}

_GYMNASIUM_ENTRY_POINTS = {
    "CartPole-v0": "gymlab.envs.gym_cartpole:CartPoleEnv",
    "CartPole-v1": "gymlab.envs.gym_cartpole:CartPoleEnv",
    "Acrobot-v1": "gymlab.envs.gym_acrobot:AcrobotEnv",
}


def make(env_id: str, **param_overrides: Any) -> tuple[Environment, Any]:
    """The JAX env and its params for `env_id`; keyword arguments replace fields of the params."""
    if env_id not in _JAX_ENVS:
        raise ValueError(f"unknown environment {env_id!r}; known: {', '.join(_JAX_ENVS)}")
    spec = get_spec(env_id)
    env_cls, params_cls = _JAX_ENVS[env_id]
    fields = {"max_steps_in_episode": spec.max_episode_steps, **param_overrides}
    return env_cls(), params_cls(**fields)


def register_gymnasium() -> None:
    """Register `gymlab/<id>` for every env with Gymnasium (idempotent)."""
    import gymnasium

    for env_id, entry_point in _GYMNASIUM_ENTRY_POINTS.items():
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
