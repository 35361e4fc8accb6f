"""Named hyperparameter presets per (algorithm, environment), each value with where it comes from.

`study` (the default) is exactly the study's hyperparameters, even where they fail; where the study is
silent the standard choice is taken and said so. `tuned` is what gymlab's own random search with
successive halving chose (the spec files in docs/tuning/, the evidence in docs/tuning.md), with its
episode budget, confirmed with 20 runs on fresh keys; every value's note says so. Every preset has a
one-line purpose (`gymlab presets` lists them; its sources with `--full`).
"""

from __future__ import annotations

import dataclasses
from typing import Any

from gymlab.errors import did_you_mean

DEFAULT_PRESET = "study"
STUDY = 'Gupta, "Reinforcement Learning - Gym Environments"'  # the study's author and title
TUTORIAL = "PyTorch DQN tutorial (the study's [5])"

# (algo, env, preset) -> {field: (value, source)}; fields not named keep the Config default, whose
# source is given in _DEFAULT_SOURCES.
_REINFORCE_STUDY = {
    "gamma": (1.0, f"{STUDY} §3.1: gamma = 1 always"),
    "hidden": ((128,), "study silent; one hidden layer of 128 ReLU units, the PyTorch REINFORCE example's width"),
    "optimizer": ("adam", "study silent; Adam, the standard with the '1e-3 used in many implementations' it cites"),
    "discount_policy_gradient": (True, "Sutton & Barto §13.4 pseudocode (the study's Figure 3): gamma^t factor"),
    "entropy_coef": (0.0, "Sutton & Barto §13.4 pseudocode (the study's Figure 3): no entropy bonus"),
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

# rl-baselines3-zoo's DQN on Acrobot-v1 (hyperparams/dqn.yml, run by SB3's DQN), as far as gymlab's DQN
# expresses it. The zoo has no CartPole-v0 entry (only CartPole-v1, 500 steps) and no REINFORCE, so this
# is the only `zoo` preset. Not expressed: train_freq 4 with gradient_steps -1 (four updates every four
# steps) runs as one update every step, the same number of updates at other moments.
ZOO = "rl-baselines3-zoo hyperparams/dqn.yml, Acrobot-v1"
SB3 = "stable-baselines3 DQN default"
_PRESETS["dqn", "Acrobot-v1", "zoo"] = {
    "lr": (6.3e-4, f"{ZOO}: learning_rate 6.3e-4"),
    "lr_decay_updates": (0, f"{ZOO}: a constant learning rate"),
    "lr_end": (0.0, "unused with a constant learning rate"),
    "gamma": (0.99, f"{ZOO}: gamma 0.99"),
    "hidden": ((256, 256), f"{ZOO}: net_arch [256, 256]"),
    "batch_size": (128, f"{ZOO}: batch_size 128"),
    "memory_size": (50_000, f"{ZOO}: buffer_size 50000"),
    "sample_replacement": (True, f"{SB3}: ReplayBuffer.sample draws indices with replacement"),
    "learning_starts": (0, f"{ZOO}: learning_starts 0 (a batch must be held first)"),
    "tau": (1.0, f"{SB3}: tau 1.0, a hard target update"),
    "target_update_every": (250, f"{ZOO}: target_update_interval 250 env steps"),
    "eps_schedule": ("linear", f"{SB3}: linear schedule over exploration_fraction of the steps"),
    "eps_start": (1.0, f"{SB3}: exploration_initial_eps 1.0"),
    "eps_end": (0.1, f"{ZOO}: exploration_final_eps 0.1"),
    "eps_linear_steps": (12_000, f"{ZOO}: exploration_fraction 0.12 of n_timesteps 1e5"),
    "eps_decay": (0.999, "unused by the linear schedule"),
    "loss": ("huber", f"{SB3}: smooth_l1_loss"),
    "optimizer": ("adam", f"{SB3}: th.optim.Adam"),
    "amsgrad": (False, f"{SB3}: Adam without AMSGrad"),
    "weight_decay": (0.0, f"{SB3}: no weight decay"),
    "grad_clip": ("norm", f"{SB3}: clip_grad_norm_ with max_grad_norm"),
    "grad_clip_max": (10.0, f"{SB3}: max_grad_norm 10"),
    "double_q": (False, f"{SB3}: plain DQN target"),
    "bootstrap_on_truncation": (True, f"{SB3}: handle_timeout_termination, bootstrapping at the time limit"),
}

# (algo, env, preset) -> what the preset is for, in one line (tuned presets: their confirmation's numbers)
_PURPOSE: dict[tuple[str, str, str], str] = {
    ("reinforce", "CartPole-v0", "study"): f"the study's setup, exactly ({STUDY} §4.1)",
    ("reinforce", "Acrobot-v1", "study"): f"the study's setup, exactly ({STUDY} §4.2)",
    ("dqn", "CartPole-v0", "study"): f"the study's setup, exactly ({STUDY} §4.3)",
    ("dqn", "Acrobot-v1", "study"): f"the study's setup, exactly ({STUDY} §4.4)",
    ("dqn", "Acrobot-v1", "zoo"): f"{ZOO}, SB3's DQN where it sets nothing, as far as gymlab's DQN expresses them",
}

_DEFAULT_SOURCES = {
    "learning_starts": f"{TUTORIAL}: learns as soon as the memory holds a batch",
    "target_update_every": f"{TUTORIAL}: soft update every step",
    "eps_linear_steps": "unused by the exponential schedule",
}


# (algo, env, preset) -> {experiment key: (value, source)}: a preset's own budget (the study gives none,
# so `study` keeps the experiment defaults; a `tuned` preset is measured within its budget)
_EXPERIMENT: dict[tuple[str, str, str], dict[str, tuple[Any, str]]] = {}


def experiment_values(algo: str, env_id: str, name: str | None = None) -> dict[str, Any]:
    """The experiment keys a preset sets (e.g. {"episodes": 450}); {} for most."""
    _entries(algo, env_id, name)  # the preset exists
    return {k: v for k, (v, _) in _EXPERIMENT.get((algo, env_id, name or DEFAULT_PRESET), {}).items()}


def _tuned(algo: str, env_id: str, search: str, episodes: int, values: dict[str, Any], confirmed: str,
           purpose: str, chunk: int | None = None, then: tuple[str, dict[str, Any]] | None = None) -> None:
    """Register preset "tuned" for (algo, env_id): the study preset with the `values` that gymlab's own
    search `search` (a spec in docs/tuning/) chose, trained `episodes` episodes (in chunks of `chunk`, the
    search's, where it is not the default: bits depend on the chunks); `then`: (a later search, the values
    it chose on top); `confirmed` is the 20-run confirmation on fresh keys, `purpose` its one line.
    docs/tuning.md holds each search's space, rungs, cost and ranking."""
    where = f"the search docs/tuning/{search}.yaml (docs/tuning.md); confirmed: {confirmed}"
    later_search, later = then or ("", {})
    study = _PRESETS[algo, env_id, "study"]
    entries = {k: (v, f"{note}; kept in tuned") for k, (v, note) in study.items() if k not in values | later}
    entries |= {k: (v, f"tuned: chosen by {where}") for k, v in values.items()}
    entries |= {k: (v, f"tuned: chosen by the search docs/tuning/{later_search}.yaml (docs/tuning.md) on top of "
                       f"docs/tuning/{search}.yaml's values; confirmed: {confirmed}") for k, v in later.items()}
    _PRESETS[algo, env_id, "tuned"] = entries
    _PURPOSE[algo, env_id, "tuned"] = purpose
    _EXPERIMENT[algo, env_id, "tuned"] = {"episodes": (episodes, f"tuned: the budget of {where}")} | (
        {} if chunk is None else {"chunk_episodes": (chunk, f"the chunks of {where}: the same bits")})


_tuned("reinforce", "CartPole-v0", "reinforce-CartPole-v0-focused", 800,
       {"lr_policy": 0.00782603, "lr_value": 0.0361864, "gamma": 0.982274, "hidden": (64,)},
       "`gymlab train reinforce CartPole-v0 --preset tuned --runs 20 --seed 2026`: 20/20 runs solve (a "
       "100-episode mean >= 195), in 244 episodes (median; quartiles 221-297; the study preset 620), 16/20 "
       "also end so (last-100 mean >= 195); converged 196.75 +- 5.04, 95% CI [193.92, 198.45]",
       "gymlab's search's values: 20/20 runs solve, in 244 episodes (median) of 800 (the study preset: 620)")
_tuned("dqn", "Acrobot-v1", "dqn-Acrobot-v1", 300,
       {"lr": 0.00253631, "gamma": 0.990498, "tau": 0.0229535, "eps_decay": 0.993919, "eps_end": 0.00585774,
        "grad_clip_max": 28.7258},
       "`gymlab train dqn Acrobot-v1 --preset tuned --runs 20 --seed 2026`: 20/20 runs solve (a 100-episode "
       "mean <= 100) and end so, in 101.5 episodes (median; quartiles 101-103; the study preset 228); "
       "converged 85.98 +- 3.23, 95% CI [84.79, 87.64]",
       "gymlab's search's values: 20/20 runs solve, in 101.5 episodes (median) of 300 (the study preset: 228)",
       chunk=25)
_tuned("reinforce", "Acrobot-v1", "reinforce-Acrobot-v1", 2000,
       {"lr_policy": 0.00752969, "lr_value": 0.0252835, "gamma": 0.995031, "hidden": (64,)},
       "`gymlab train reinforce Acrobot-v1 --preset tuned --runs 20 --seed 2026` (the study experiment's 2000 "
       "episodes): 20/20 runs solve (a 100-episode mean <= 100), 17/20 end so, in 426.5 episodes (median; "
       "quartiles 284.5-511.25; the study preset 1636 and 14/20); converged 92.94 +- 8.14, 95% CI [90.35, 97.85]; "
       "--seed 4040 also 20/20; without the entropy bonus 17/20 (2026) and 13/20 (77)",
       "gymlab's searches' values, an entropy bonus among them: 20/20 runs solve, in 426.5 episodes (median) "
       "of 2000 (the study preset: 1636, 14/20)",
       then=("reinforce-Acrobot-v1-entropy", {"entropy_coef": 0.4}))
_tuned("dqn", "CartPole-v0", "dqn-CartPole-v0-focused", 450,
       {"lr": 0.00117622, "gamma": 0.98673, "tau": 0.0157321, "eps_decay": 0.997763, "eps_end": 0.00210801,
        "grad_clip_max": 44.2411, "lr_decay_updates": 40000, "hidden": (128, 128)},
       "`gymlab train dqn CartPole-v0 --preset tuned --runs 20 --seed 1111`: 19/20 runs solve (a 100-episode "
       "mean >= 195), 18/20 end so, in 189.5 episodes (median of the solved and unsolved; quartiles 174-210.5; "
       "the study preset: 0/20); converged 198.06 +- 5.51, 95% CI [194.06, 199.82]; the squared-error loss "
       "was chosen on --seed 9090 (19/20; the Huber loss 14/20) and confirmed on 1111, 3030 (19/20; the Huber "
       "loss 17/20) and 7070 (19/20); the decay over 40000 updates (the search's 60000 gave 15/20 "
       "with --seed 2026, 40000 18/20 with the same keys) was chosen on --seed 2026",
       "gymlab's searches' values, the squared-error loss among them: 19/20 runs solve, in 189.5 episodes "
       "(median) of 450 (the study preset: 0/20)",
       then=("dqn-CartPole-v0-loss", {"loss": "mse"}))


def _load_plugins() -> None:
    """Merge the presets of algorithms that keep their own (`gymlab.agents.<algo>.presets`: PRESETS,
    PURPOSE and EXPERIMENT keyed by (env, preset)), so a new algorithm brings its presets in its package."""
    from gymlab import agents

    for algo in agents.ALGORITHMS:
        module = agents.get(algo).presets_module
        if module is None:
            continue
        for (env_id, name), entries in module.PRESETS.items():
            _PRESETS[algo, env_id, name] = entries
        for (env_id, name), entries in getattr(module, "EXPERIMENT", {}).items():
            _EXPERIMENT[algo, env_id, name] = entries
        for (env_id, name), purpose in module.PURPOSE.items():
            _PURPOSE[algo, env_id, name] = purpose


_load_plugins()


def default_preset(algo: str, env_id: str) -> str | None:
    """The preset used when none is named: "study" where it exists, else None (the Config defaults)."""
    return DEFAULT_PRESET if (algo, env_id, DEFAULT_PRESET) in _PRESETS else None


def _config_cls(algo: str):
    from gymlab import agents

    return agents.get(algo).Config


def _entries(algo: str, env_id: str, name: str | None) -> dict[str, tuple[Any, str]]:
    name = name or DEFAULT_PRESET
    try:
        return _PRESETS[algo, env_id, name]
    except KeyError:
        known = [n for a, e, n in sorted(_PRESETS) if (a, e) == (algo, env_id)]
        raise ValueError(f"no preset {name!r} for {algo} on {env_id}{did_you_mean(name, known)}") from None


def has_presets(algo: str, env_id: str) -> bool:
    """Whether any preset exists for `algo` on `env_id` (CartPole-v1 has none: the Config defaults)."""
    return any(a == algo and e == env_id for a, e, _ in _PRESETS)


def get_preset(algo: str, env_id: str, name: str | None = None) -> Any:
    """The agent Config of preset `name` (default "study") for `algo` on `env_id`."""
    entries = _entries(algo, env_id, name)
    return _config_cls(algo)(**{k: v for k, (v, _) in entries.items()})


def preset_names() -> list[tuple[str, str, str, str]]:
    """(algo, env, preset, purpose) of every preset, sorted; builds no Config."""
    return [(*key, _PURPOSE[key]) for key in sorted(_PRESETS)]


def list_presets() -> list[dict[str, Any]]:
    """Every preset: {"algo", "env", "preset", "purpose", "values": {field: value}, "sources": {field: note},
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
        rows.append({"algo": algo, "env": env_id, "preset": name, "purpose": _PURPOSE[algo, env_id, name],
                     "values": values, "sources": sources,
                     "experiment": {k: v for k, (v, _) in experiment.items()},
                     "experiment_sources": {k: note for k, (_, note) in experiment.items()}})
    return rows
