"""What each environment id means for an experiment: its time limit and when it counts as solved.

Plots, reports and statistics read these instead of importing environment or agent code.
"""

from __future__ import annotations

import dataclasses


@dataclasses.dataclass(frozen=True)
class EnvSpec:
    """Static facts about a registered environment id."""

    id: str
    max_episode_steps: int
    reward_threshold: float
    # The study measures episode length: CartPole is solved when long, Acrobot when short.
    solved_length: float
    length_goal: str  # "max": longer is better; "min": shorter is better

    def is_solved(self, mean_length: float) -> bool:
        """Whether a mean episode length over 100 episodes meets the solve criterion."""
        if self.length_goal == "max":
            return mean_length >= self.solved_length
        return mean_length <= self.solved_length


SPECS: dict[str, EnvSpec] = {
    "CartPole-v0": EnvSpec("CartPole-v0", 200, 195.0, 195.0, "max"),
    "CartPole-v1": EnvSpec("CartPole-v1", 500, 475.0, 475.0, "max"),
    "Acrobot-v1": EnvSpec("Acrobot-v1", 500, -100.0, 100.0, "min"),
}


def get_spec(env_id: str) -> EnvSpec:
    """The spec of `env_id`, or a ValueError naming the known ids."""
    try:
        return SPECS[env_id]
    except KeyError:
        known = ", ".join(sorted(SPECS))
        raise ValueError(f"unknown environment {env_id!r}; known: {known}") from None
