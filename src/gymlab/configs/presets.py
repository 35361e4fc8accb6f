"""Named hyperparameter presets per (algorithm, environment), each value with where it comes from.

`study` (the default) is exactly the study's hyperparameters, even where they fail; where the study is
silent the standard choice is taken and said so. `tuned` is measured in gymlab to solve the task; its
notes give the command that measured it.
"""

from __future__ import annotations

import dataclasses
from typing import Any

DEFAULT_PRESET = "study"
STUDY = "the study (000_57967d32df23fedf)"
TUTORIAL = "PyTorch DQN tutorial (the study's [5])"
LEARN = "python bench/train.py learn"

# (algo, env, preset) -> {field: (value, source)}; fields not named keep the Config default, whose
# source is given in _DEFAULT_SOURCES.
_REINFORCE_STUDY = {
    "gamma": (1.0, f"{STUDY} §3.1: gamma = 1 always"),
    "hidden": ((128,), "study silent; one hidden layer of 128 ReLU units, the PyTorch REINFORCE example's width"),
    "optimizer": ("adam", "study silent; Adam, the standard with the '1e-3 used in many implementations' it cites"),
    "discount_policy_gradient": (True, "Sutton & Barto §13.4 pseudocode (the study's Figure 3): gamma^t factor"),
}
_DQN_STUDY = {
    "gamma": (1.0, f"{STUDY} §3.2: gamma = 1 always"),
    "lr": (1e-4, f"{STUDY} §4.3/§4.4: lr = 1e-4"),
    "lr_decay_updates": (0, f"{STUDY} §4.3 and {TUTORIAL}: a constant learning rate"),
    "lr_end": (0.0, "unused with a constant learning rate"),
    "batch_size": (128, f"{STUDY} §3.2: mini-batch of 128 (also {TUTORIAL})"),
    "memory_size": (10_000, f"{TUTORIAL}: ReplayMemory(10000); the study gives no size"),
    "sample_replacement": (False, f"{TUTORIAL}: random.sample(memory, BATCH_SIZE), without replacement"),
    "tau": (0.005, f"{STUDY} §4.3: tau = 0.005, from {TUTORIAL}"),
    "eps_start": (0.9, f"{STUDY} §4.3: epsilon = 0.9"),
    "eps_decay": (0.999, f"{STUDY} §4.3: epsilon * 0.999 every time step"),
    "eps_end": (0.05, f"{STUDY} §4.3: until a value of 0.05"),
    "eps_schedule": ("exponential", f"{STUDY} §4.3: multiplicative decay per step"),
    "loss": ("huber", f"{TUTORIAL}: SmoothL1Loss"),
    "optimizer": ("adamw", f"{TUTORIAL}: optim.AdamW"),
    "amsgrad": (True, f"{TUTORIAL}: AdamW(amsgrad=True)"),
    "weight_decay": (0.01, f"{TUTORIAL}: AdamW's default weight_decay 0.01"),
    "grad_clip": ("value", f"{TUTORIAL}: clip_grad_value_"),
    "grad_clip_max": (100.0, f"{TUTORIAL}: clip_grad_value_(..., 100)"),
    "double_q": (False, f"{TUTORIAL}: plain DQN target max_a Q'(s', a)"),
    "bootstrap_on_truncation": (True, "issue #3: bootstrap through time-limit truncation (the study is silent)"),
}

_PRESETS: dict[tuple[str, str, str], dict[str, tuple[Any, str]]] = {
    ("reinforce", "CartPole-v0", "study"): _REINFORCE_STUDY | {
        "lr_policy": (1e-3, f"{STUDY} §4.1: alpha_theta = 1e-3"),
        "lr_value": (1e-3, f"{STUDY} §4.1: alpha_w = 1e-3"),
    },
    ("reinforce", "Acrobot-v1", "study"): _REINFORCE_STUDY | {
        "lr_policy": (8e-4, f"{STUDY} §4.2: alpha_theta = 8e-4"),
        "lr_value": (8e-4, f"{STUDY} §4.2: alpha_w = 8e-4"),
    },
    ("dqn", "CartPole-v0", "study"): _DQN_STUDY | {
        "hidden": ((64, 64), f"{STUDY} §4.3: 64 hidden units, in the tutorial's two hidden layers"),
    },
    ("dqn", "Acrobot-v1", "study"): _DQN_STUDY | {
        "hidden": ((128, 128), f"{STUDY} §4.4: 128 hidden units, in the tutorial's two hidden layers"),
    },
}

_DEFAULT_SOURCES = {
    "learning_starts": f"{TUTORIAL}: learns as soon as the memory holds a batch",
    "target_update_every": f"{TUTORIAL}: soft update every step",
    "eps_linear_steps": "unused by the exponential schedule",
}


def _tuned(algo: str, env_id: str, measured: str, changes: dict[str, tuple[Any, str]]) -> None:
    """Register preset "tuned" for (algo, env_id): the study preset with `changes`; every value's note
    ends with the measurement `measured`."""
    study = _PRESETS[algo, env_id, "study"]
    entries = {k: (v, f"{note}; kept in tuned") for k, (v, note) in study.items()}
    entries |= {k: (v, f"tuned: {note}") for k, (v, note) in changes.items()}
    _PRESETS[algo, env_id, "tuned"] = {k: (v, f"{note}; measured: {measured}") for k, (v, note) in entries.items()}


_tuned(
    "reinforce", "CartPole-v0",
    f"`{LEARN} reinforce CartPole-v0 tuned --runs 20 --episodes 1000`: all 20 runs reach a 100-episode mean "
    "of >= 195 (first at episodes 427-847), last-100 means 190-200",
    {},
)
_tuned(
    "dqn", "CartPole-v0",
    f"`{LEARN} dqn CartPole-v0 tuned --runs 16 --episodes 500` (seed 0): all 16 runs reach a 100-episode "
    "mean >= 195 (first at episodes 227-451); last-100 mean 175.7, 12/16 runs >= 195, 2 runs collapse late "
    "(32.9, 9.6): DQN on CartPole stays fragile. Re-measured after the key-split change (30b815d) as the "
    "`tuned` variant of `gymlab reproduce` (5 runs x 500 episodes): 5/5 runs solve, last-100 mean 187.8 +- 27.2. "
    "Re-measured with the PyTorch-equal AdamW/AMSGrad and sampling without replacement (issue 9), the same "
    "reproduce variant: 4/5 runs solve, last-100 mean 166.6 +- 73.6, 95% CI [67.95, 200]",
    {
        "gamma": (0.99, "PERF-NOTES: gamma 0.99 instead of 1 bounds Q (<= 100) instead of letting it grow"),
        "lr": (1e-3, "PERF-NOTES: lr 5e-4 to 1e-3 learns within a few hundred episodes"),
        "lr_decay_updates": (50_000, "lr falls linearly to 0 over 50k updates: without it runs that solve "
                             "later collapse as Q overshoots 1/(1-gamma) (measured; constant lr: 2-4/8 solved)"),
        "lr_end": (0.0, "see lr_decay_updates; lr_end 1e-5 still let 1-2 of 8 runs collapse"),
        "hidden": ((128, 128), "the PyTorch tutorial's width; with 64 units 2 of 16 runs stalled (seeds 0 and 1)"),
        "memory_size": (100_000, "larger than a run's steps: early failures stay in the memory"),
        "eps_end": (0.01, "exploring at 5% at the end is what makes the study's runs collapse"),
        "eps_decay": (0.9995, "slower decay (floor after ~9k steps): with 0.999, 2 of 16 runs (seeds 0, 1) "
                      "never reached the goal"),
    },
)


# (algo, env, preset) -> {experiment key: (value, source)}: a preset's own budget (the study gives none,
# so `study` keeps the experiment defaults; a `tuned` preset is measured within its budget)
_EXPERIMENT: dict[tuple[str, str, str], dict[str, tuple[Any, str]]] = {}


def experiment_values(algo: str, env_id: str, name: str | None = None) -> dict[str, Any]:
    """The experiment keys a preset sets (e.g. {"episodes": 450}); {} for most."""
    _entries(algo, env_id, name)  # the preset exists
    return {k: v for k, (v, _) in _EXPERIMENT.get((algo, env_id, name or DEFAULT_PRESET), {}).items()}


def _config_cls(algo: str):
    from gymlab import agents

    return agents.get(algo).Config


def _entries(algo: str, env_id: str, name: str | None) -> dict[str, tuple[Any, str]]:
    name = name or DEFAULT_PRESET
    try:
        return _PRESETS[algo, env_id, name]
    except KeyError:
        known = ", ".join("/".join(k) for k in sorted(_PRESETS))
        raise ValueError(f"no preset {name!r} for {algo} on {env_id}; known: {known}") from None


def get_preset(algo: str, env_id: str, name: str | None = None) -> Any:
    """The agent Config of preset `name` (default "study") for `algo` on `env_id`."""
    entries = _entries(algo, env_id, name)
    return _config_cls(algo)(**{k: v for k, (v, _) in entries.items()})


def list_presets() -> list[dict[str, Any]]:
    """Every preset: {"algo", "env", "preset", "values": {field: value}, "sources": {field: note},
    "experiment": {key: value}, "experiment_sources": {key: note}}, with all Config fields (those the preset
    does not set say why their default stands) and the experiment keys it sets (its episode budget)."""
    rows = []
    for (algo, env_id, name), entries in sorted(_PRESETS.items()):
        cfg = get_preset(algo, env_id, name)
        values = dataclasses.asdict(cfg)
        sources = {
            k: entries[k][1] if k in entries else _DEFAULT_SOURCES.get(k, "Config default")
            for k in values
        }
        experiment = _EXPERIMENT.get((algo, env_id, name), {})
        rows.append({"algo": algo, "env": env_id, "preset": name, "values": values, "sources": sources,
                     "experiment": {k: v for k, (v, _) in experiment.items()},
                     "experiment_sources": {k: note for k, (_, note) in experiment.items()}})
    return rows
