"""What the study reports, in one place, so the report can put gymlab's numbers beside it.

Source: S. S. Gupta, "Reinforcement Learning - Gym Environments" (the study text kept at
shared/study/000_57967d32df23fedf.txt), sections 4.1-4.4 and 5. Each converged mean is the study's
"converging to an average of ... over 20 runs" (mean episode length); the study states no spread, CI or
episode count for these numbers. Hyperparameters are as the text gives them (gamma = 1 throughout; DQN:
replay mini-batch ("recall size") 128, soft target update tau = 0.005).
"""

from __future__ import annotations

import dataclasses

SOURCE = ("S. S. Gupta, \"Reinforcement Learning - Gym Environments\", sections 4.1-4.4 "
          "(converged means over 20 runs) and 5 (conclusion)")


@dataclasses.dataclass(frozen=True)
class StudyResult:
    """One experiment of the study: its converged mean episode length and the setup it states."""

    algo: str
    env: str
    converged_mean: float
    runs: int
    section: str
    figure: str
    hyperparameters: str


RESULTS: dict[tuple[str, str], StudyResult] = {
    ("reinforce", "CartPole-v0"): StudyResult(
        "reinforce", "CartPole-v0", 197.564, 20, "4.1", "Figure 4", "alpha_theta = 1e-3, alpha_w = 1e-3, gamma = 1"),
    ("reinforce", "Acrobot-v1"): StudyResult(
        "reinforce", "Acrobot-v1", 93.395, 20, "4.2", "Figure 5", "alpha_theta = 8e-4, alpha_w = 8e-4, gamma = 1"),
    ("dqn", "CartPole-v0"): StudyResult(
        "dqn", "CartPole-v0", 198.7285, 20, "4.3", "Figure 6",
        "lr = 1e-4, epsilon 0.9 decayed x0.999 per step to 0.05, tau = 0.005, 64 hidden units, "
        "batch 128, gamma = 1"),
    ("dqn", "Acrobot-v1"): StudyResult(
        "dqn", "Acrobot-v1", 95.1725, 20, "4.4", "Figure 7",
        "lr = 1e-4, epsilon 0.9 decayed x0.999 per step to 0.05, tau = 0.005, 128 hidden units, "
        "batch 128, gamma = 1"),
}

# Section 5: "DQN with Experience Replay performed similarly to REINFORCE in terms of returns, but
# drastically better in terms of number of episodes, in both the environments."
CONCLUSION = ("DQN performs similarly to REINFORCE in converged episode length but needs far fewer "
              "episodes, on both environments (section 5)")


def study_result(algo: str, env: str) -> StudyResult | None:
    """The study's result for (algo, env), or None if the study has no such experiment."""
    return RESULTS.get((algo, env))
