"""What the study reports, in one place, and how the report words a folder's numbers beside it: only a
folder with the study's setup (`is_reproduction`) is called reproduced or not.

Source: S. S. Gupta, "Reinforcement Learning - Gym Environments" (the study text kept at
shared/study/000_57967d32df23fedf.txt), sections 4.1-4.4 and 5. Each converged mean is the study's
"converging to an average of ... over 20 runs" (mean episode length); the study states no spread, CI or
episode count for these numbers. Hyperparameters are as the text gives them (gamma = 1 throughout; DQN:
replay mini-batch ("recall size") 128, soft target update tau = 0.005).
"""

from __future__ import annotations

import dataclasses
from typing import Any

from gymlab.report.render import number as _f

SOURCE = ("S. S. Gupta, \"Reinforcement Learning - Gym Environments\", sections 4.1-4.4 "
          "(converged means over 20 runs) and 5 (conclusion)")


@dataclasses.dataclass(frozen=True)
class StudyResult:
    """One experiment of the study: its converged mean episode length and the setup it states, in words
    (`hyperparameters`) and as the agent values of a config.yaml (`values`, the `study` preset's reading:
    "64 hidden units" in the PyTorch tutorial's two hidden layers)."""

    algo: str
    env: str
    converged_mean: float
    runs: int
    section: str
    figure: str
    hyperparameters: str
    values: dict[str, Any]


_DQN = {"lr": 1e-4, "eps_start": 0.9, "eps_decay": 0.999, "eps_end": 0.05, "eps_schedule": "exponential",
        "tau": 0.005, "batch_size": 128, "gamma": 1.0}


RESULTS: dict[tuple[str, str], StudyResult] = {
    ("reinforce", "CartPole-v0"): StudyResult(
        "reinforce", "CartPole-v0", 197.564, 20, "4.1", "Figure 4", "alpha_theta = 1e-3, alpha_w = 1e-3, gamma = 1",
        {"lr_policy": 1e-3, "lr_value": 1e-3, "gamma": 1.0}),
    ("reinforce", "Acrobot-v1"): StudyResult(
        "reinforce", "Acrobot-v1", 93.395, 20, "4.2", "Figure 5", "alpha_theta = 8e-4, alpha_w = 8e-4, gamma = 1",
        {"lr_policy": 8e-4, "lr_value": 8e-4, "gamma": 1.0}),
    ("dqn", "CartPole-v0"): StudyResult(
        "dqn", "CartPole-v0", 198.7285, 20, "4.3", "Figure 6",
        "lr = 1e-4, epsilon 0.9 decayed x0.999 per step to 0.05, tau = 0.005, 64 hidden units, "
        "batch 128, gamma = 1", _DQN | {"hidden": [64, 64]}),
    ("dqn", "Acrobot-v1"): StudyResult(
        "dqn", "Acrobot-v1", 95.1725, 20, "4.4", "Figure 7",
        "lr = 1e-4, epsilon 0.9 decayed x0.999 per step to 0.05, tau = 0.005, 128 hidden units, "
        "batch 128, gamma = 1", _DQN | {"hidden": [128, 128]}),
}

# Section 5: "DQN with Experience Replay performed similarly to REINFORCE in terms of returns, but
# drastically better in terms of number of episodes, in both the environments."
CONCLUSION = ("DQN performs similarly to REINFORCE in converged episode length but needs far fewer "
              "episodes, on both environments (section 5)")


def study_result(algo: str, env: str) -> StudyResult | None:
    """The study's result for (algo, env), or None if the study has no such experiment."""
    return RESULTS.get((algo, env))


def setup_differences(config: dict, ref: StudyResult) -> dict[str, tuple[Any, Any]]:
    """{key: (the folder's value, the study's)} for each value the study states that `config` (a
    config.yaml) sets otherwise; a value the config lacks counts as different."""
    agent = config.get("agent") or {}
    plain = lambda v: list(v) if isinstance(v, (list, tuple)) else v  # noqa: E731 - YAML lists, Python tuples
    return {k: (agent.get(k), v) for k, v in ref.values.items() if plain(agent.get(k)) != plain(v)}


def is_reproduction(config: dict, ref: StudyResult | None) -> bool:
    """Whether a folder of `config` repeats the study's experiment `ref`: the `study` preset with every
    value the study states."""
    return ref is not None and config.get("preset") == "study" and not setup_differences(config, ref)


def ci_fact(summary: dict, study_mean: float | None) -> tuple[str, str]:
    """("yes"/"no"/"—", a sentence on gymlab's CI beside the study's number)."""
    conv = summary["converged"]
    if study_mean is None:
        return "—", "the study reports no number for this experiment"
    if conv["ci_low"] is None or conv["ci_high"] is None:
        return "—", f"cannot be judged: {conv['n']} finite run(s), a CI needs at least 2"
    interval = f"95% CI [{_f(conv['ci_low'])}, {_f(conv['ci_high'])}]"
    measured = f"{_f(conv['mean'])} ± {_f(conv['std'])} over {conv['n']} runs"
    if conv["ci_low"] <= study_mean <= conv["ci_high"]:
        return "yes", f"the study's {study_mean} lies inside gymlab's {interval} ({measured})"
    return "no", f"gymlab measured {measured}, {interval}; the study reports {study_mean}"


def study_verdict(summary: dict, study_mean: float | None) -> tuple[str, str]:
    """("yes"/"no"/"—", a sentence) on whether a reproduction reproduced the study's number: inside gymlab's CI."""
    mark, fact = ci_fact(summary, study_mean)
    return mark, {"yes": "reproduced: ", "no": "not reproduced: "}.get(mark, "") + fact


def experiment_verdict(config: dict, summary: dict, ref: StudyResult | None) -> str:
    """The sentence on one folder of `config` (its config.yaml): reproduced or not for a reproduction,
    else "not a reproduction" with what sets it apart."""
    if ref is None or is_reproduction(config, ref):
        return study_verdict(summary, ref.converged_mean if ref else None)[1]
    why = [_preset(config)] if config.get("preset") != "study" else []
    differ = list(setup_differences(config, ref))
    why += [f"{', '.join(differ)} {'differs' if len(differ) == 1 else 'differ'} from the study's"] if differ else []
    return f"not a reproduction ({'; '.join(why)}): {ci_fact(summary, ref.converged_mean)[1]}"


def setup_cell(config: dict, ref: StudyResult | None) -> str:
    """The main table's "setup": "the study's" for a reproduction, else "preset tuned: lr, gamma differ"."""
    if ref is not None and is_reproduction(config, ref):
        return "the study's"
    differ = list(setup_differences(config, ref)) if ref is not None else []
    return _preset(config) + (f": {', '.join(differ)} differ" if differ else "")


def setup_text(config: dict, ref: StudyResult | None) -> str:
    """The folder's own setup from its config.yaml (with the values the study states, where it has the
    experiment, and the study's own words)."""
    text = f"Setup (its config.yaml): {_preset(config)}, {config.get('runs')} runs x {config.get('episodes')} episodes"
    if ref is None:
        return text + "."
    agent = config.get("agent") or {}
    values = ", ".join(f"{k} = {_value(agent.get(k))}" for k in ref.values)
    return f"{text}; {values}. The study's ({ref.section}, {ref.figure}): {ref.hyperparameters}."


def _preset(config: dict) -> str:
    """"preset tuned", or "no preset" (the Config defaults)."""
    return f"preset {config['preset']}" if config.get("preset") else "no preset"


def _value(v: Any) -> str:
    """A config value as the report writes it: lists as (64, 64), a missing one as "not set"."""
    if isinstance(v, list):
        return f"({', '.join(map(str, v))})"
    return "not set" if v is None else str(v)
