"""PPO's named presets, each value with its source and each preset with its purpose (merged into
`gymlab presets` by configs/presets.py).

`cleanrl` is CleanRL's ppo.py as it is (its `Args`: the Config defaults) on every compiled env; `zoo`
is rl-baselines3-zoo's hyperparams/ppo.yml (run by SB3's PPO) for CartPole-v1 and Acrobot-v1, as far as
gymlab's PPO expresses it. Without a named preset PPO trains with the Config defaults, CleanRL's.
"""

from __future__ import annotations

from typing import Any

CLEANRL = "CleanRL ppo.py (Args)"
ZOO = "rl-baselines3-zoo hyperparams/ppo.yml"
SB3 = "stable-baselines3 PPO"

_CLEANRL = {
    "num_envs": (4, f"{CLEANRL}: num_envs 4"),
    "num_steps": (128, f"{CLEANRL}: num_steps 128"),
    "update_epochs": (4, f"{CLEANRL}: update_epochs 4"),
    "num_minibatches": (4, f"{CLEANRL}: num_minibatches 4"),
    "lr": (2.5e-4, f"{CLEANRL}: learning_rate 2.5e-4"),
    "anneal_lr": (True, f"{CLEANRL}: anneal_lr True"),
    "anneal_timesteps": (500_000, f"{CLEANRL}: total_timesteps 500000"),
    "anneal_clip": (False, f"{CLEANRL}: a constant clip_coef"),
    "gamma": (0.99, f"{CLEANRL}: gamma 0.99"),
    "gae_lambda": (0.95, f"{CLEANRL}: gae_lambda 0.95"),
    "clip_coef": (0.2, f"{CLEANRL}: clip_coef 0.2"),
    "clip_vloss": (True, f"{CLEANRL}: clip_vloss True"),
    "norm_adv": (True, f"{CLEANRL}: norm_adv True"),
    "ent_coef": (0.01, f"{CLEANRL}: ent_coef 0.01"),
    "vf_coef": (0.5, f"{CLEANRL}: vf_coef 0.5"),
    "max_grad_norm": (0.5, f"{CLEANRL}: max_grad_norm 0.5"),
    "adam_eps": (1e-5, f"{CLEANRL}: optim.Adam(eps=1e-5)"),
    "hidden": ((64, 64), f"{CLEANRL}: Agent's two 64-unit tanh layers, actor and critic apart"),
    "bootstrap_on_truncation": (False, f"{CLEANRL}: next_done = terminations | truncations, no bootstrap"),
}

# What SB3's PPO does where the zoo sets nothing (each entry overridden below where the zoo sets it).
_SB3 = {
    "lr": (3e-4, f"{SB3}: learning_rate 3e-4"),
    "anneal_lr": (False, f"{SB3}: a constant learning rate unless the zoo says lin_"),
    "anneal_clip": (False, f"{SB3}: a constant clip_range unless the zoo says lin_"),
    "clip_coef": (0.2, f"{SB3}: clip_range 0.2"),
    "clip_vloss": (False, f"{SB3}: clip_range_vf None (no value clipping)"),
    "norm_adv": (True, f"{SB3}: normalize_advantage True"),
    "ent_coef": (0.0, f"{SB3}: ent_coef 0.0"),
    # SB3's value loss is F.mse_loss (no 1/2); gymlab's, as CleanRL's, is 0.5 (v - G)^2: twice vf_coef is the same
    "vf_coef": (1.0, f"{SB3}: vf_coef 0.5 on mse_loss, = 1.0 on gymlab's 0.5 (v - G)^2"),
    "max_grad_norm": (0.5, f"{SB3}: max_grad_norm 0.5"),
    "adam_eps": (1e-5, f"{SB3}: ActorCriticPolicy's Adam eps 1e-5"),
    "hidden": ((64, 64), f"{SB3}: MlpPolicy net_arch pi [64, 64], vf [64, 64], tanh, orthogonal init"),
    "bootstrap_on_truncation": (True, f"{SB3}: at a timeout the reward gets gamma V(terminal observation)"),
}

_ZOO_CARTPOLE = _SB3 | {
    "num_envs": (8, f"{ZOO}, CartPole-v1: n_envs 8"),
    "num_steps": (32, f"{ZOO}, CartPole-v1: n_steps 32"),
    "num_minibatches": (1, f"{ZOO}, CartPole-v1: batch_size 256 = the whole rollout of 8 x 32"),
    "update_epochs": (20, f"{ZOO}, CartPole-v1: n_epochs 20"),
    "lr": (1e-3, f"{ZOO}, CartPole-v1: learning_rate lin_1e-3"),
    "anneal_lr": (True, f"{ZOO}, CartPole-v1: learning_rate lin_1e-3 (linear to 0)"),
    "anneal_clip": (True, f"{ZOO}, CartPole-v1: clip_range lin_0.2 (linear to 0)"),
    "anneal_timesteps": (100_000, f"{ZOO}, CartPole-v1: n_timesteps 1e5"),
    "gamma": (0.98, f"{ZOO}, CartPole-v1: gamma 0.98"),
    "gae_lambda": (0.8, f"{ZOO}, CartPole-v1: gae_lambda 0.8"),
}

# Not expressed: the zoo's `normalize: true` (VecNormalize of observations and rewards) for Acrobot-v1.
_ZOO_ACROBOT = _SB3 | {
    "num_envs": (16, f"{ZOO}, Acrobot-v1: n_envs 16"),
    "num_steps": (256, f"{ZOO}, Acrobot-v1: n_steps 256"),
    "num_minibatches": (64, f"{ZOO}, Acrobot-v1: SB3's batch_size 64 of the 16 x 256 rollout"),
    "update_epochs": (4, f"{ZOO}, Acrobot-v1: n_epochs 4"),
    "anneal_timesteps": (1_000_000, f"{ZOO}, Acrobot-v1: n_timesteps 1e6 (unused: a constant lr)"),
    "gamma": (0.99, f"{ZOO}, Acrobot-v1: gamma 0.99"),
    "gae_lambda": (0.94, f"{ZOO}, Acrobot-v1: gae_lambda 0.94"),
}

# (env, preset) -> {Config field: (value, source)}
PRESETS: dict[tuple[str, str], dict[str, tuple[Any, str]]] = {
    **{(env, "cleanrl"): _CLEANRL for env in ("CartPole-v0", "CartPole-v1", "Acrobot-v1")},
    ("CartPole-v1", "zoo"): _ZOO_CARTPOLE,
    ("Acrobot-v1", "zoo"): _ZOO_ACROBOT,
}

# (env, preset) -> what the preset is for, in one line
PURPOSE: dict[tuple[str, str], str] = {
    **{(env, "cleanrl"): f"{CLEANRL} as it is, the Config defaults"
       for env in ("CartPole-v0", "CartPole-v1", "Acrobot-v1")},
    **{(env, "zoo"): f"{ZOO}, {env}, SB3's PPO where it sets nothing, as far as gymlab's PPO expresses them"
       for env in ("CartPole-v1", "Acrobot-v1")},
}

# (env, preset) -> {experiment key: (value, source)}: episodes that cover the zoo's n_timesteps (the lr
# and clip range are 0 after CartPole's 1e5 steps, so later episodes only measure the learned policy).
EXPERIMENT: dict[tuple[str, str], dict[str, tuple[Any, str]]] = {
    ("CartPole-v1", "zoo"): {"episodes": (600, f"{ZOO}: n_timesteps 1e5 end within 600 episodes (2.1e5-2.5e5 "
                                                "steps measured, bench/ppo_learning.py)")},
    ("Acrobot-v1", "zoo"): {"episodes": (3000, f"{ZOO}: n_timesteps 1e6 cut to 3000 episodes (2.9e5-3.0e5 steps "
                                                "measured: every run had solved by 9e4, bench/ppo_learning.py)")},
}
