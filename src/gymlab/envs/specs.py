"""What each environment id means for an experiment: its time limit and when it counts as solved.

Plots, reports and statistics read these instead of importing environment or agent code.
`gymnasium:<id>` names a real Gymnasium environment (trained through the host loop): for the ids gymlab
also has, the same criterion as gymlab's; for the others, Gymnasium's registry gives the time limit and
the reward threshold, and the criterion is on the episode's return.
"""

from __future__ import annotations

import dataclasses
import math

from gymlab.errors import did_you_mean

GYMNASIUM_PREFIX = "gymnasium:"


@dataclasses.dataclass(frozen=True)
class EnvSpec:
    """Static facts about a registered environment id."""

    id: str
    max_episode_steps: int
    reward_threshold: float
    # The study measures episode length: CartPole is solved when long, Acrobot when short.
    solved_length: float
    length_goal: str  # "max": longer is better; "min": shorter is better
    # The record column the criterion is on: "length" (the study's) or "return" (Gymnasium's reward
    # threshold); for "return", solved_length / length_goal are the threshold and direction on returns.
    metric: str = "length"

    def is_solved(self, mean_length: float) -> bool:
        """Whether a mean over 100 episodes of `metric` (the length by default) meets the criterion."""
        if self.length_goal == "max":
            return mean_length >= self.solved_length
        return mean_length <= self.solved_length


SPECS: dict[str, EnvSpec] = {
    "CartPole-v0": EnvSpec("CartPole-v0", 200, 195.0, 195.0, "max"),
    "CartPole-v1": EnvSpec("CartPole-v1", 500, 475.0, 475.0, "max"),
    "Acrobot-v1": EnvSpec("Acrobot-v1", 500, -100.0, 100.0, "min"),
}


def is_gymnasium(env_id: str) -> bool:
    """Whether `env_id` names a Gymnasium environment (gymnasium:<id>), stepped in a host loop."""
    return env_id.startswith(GYMNASIUM_PREFIX)


def preset_env(env_id: str) -> str | None:
    """The gymlab id whose presets apply to `env_id`: itself, the id behind gymnasium:<id> when gymlab
    has it, else None (a Gymnasium env gymlab has no preset for: the Config defaults)."""
    name = env_id.removeprefix(GYMNASIUM_PREFIX)
    return name if name in SPECS else None


def get_spec(env_id: str) -> EnvSpec:
    """The spec of `env_id` (a gymlab id or gymnasium:<id>), or a ValueError naming the known ids."""
    if env_id.startswith(GYMNASIUM_PREFIX):
        return _gymnasium_spec(env_id)
    try:
        return SPECS[env_id]
    except KeyError:
        raise ValueError(f"unknown environment {env_id!r}{unknown_env_hint(env_id)}") from None


def unknown_env_hint(env_id: str) -> str:
    """The end of the message for an unknown id: the nearest known id, else the ids gymlab knows."""
    known = sorted(SPECS)
    return did_you_mean(env_id, known, f"known: {', '.join(known)}, or gymnasium:<id> for a Gymnasium environment")


def _gymnasium_spec(env_id: str) -> EnvSpec:
    """The spec of gymnasium:<id>: gymlab's criterion for gymlab's ids, else the registry's threshold on
    returns (never solved without one); ValueError for an unknown id or one without a time limit."""
    name = env_id.removeprefix(GYMNASIUM_PREFIX)
    if name in SPECS:
        return dataclasses.replace(SPECS[name], id=env_id)
    import gymnasium  # gymlab/<id> are registered by the import hook gymlab's __init__ installed

    try:
        reg = gymnasium.spec(name)
    except gymnasium.error.Error as e:
        raise ValueError(f"unknown Gymnasium environment {name!r} ({str(e).splitlines()[0]})") from None
    if reg.max_episode_steps is None:
        raise ValueError(f"Gymnasium environment {name!r} has no time limit (max_episode_steps); gymlab needs one")
    threshold = math.inf if reg.reward_threshold is None else float(reg.reward_threshold)
    return EnvSpec(env_id, int(reg.max_episode_steps), threshold, threshold, "max", metric="return")
