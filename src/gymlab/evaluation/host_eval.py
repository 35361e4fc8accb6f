"""Greedy episodes of saved parameters on a real Gymnasium environment (results folders of gymnasium:<id>).

The compiled evaluation cannot step a Python environment, so these episodes run in a host loop with the
trainer's jitted greedy action; episode e of run r resets with a seed drawn from (seed, r, e) alone.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def _episode(trainer: Any, params: Any, env: Any, seed: int, frames: list | None) -> tuple[int, float]:
    """(length, return) of one greedy episode; appends rgb frames to `frames` when given."""
    obs, _ = env.reset(seed=seed)
    if frames is not None:
        frames.append(env.render())
    length, total, done = 0, 0.0, False
    while not done:
        action = int(trainer.greedy_action(params, np.asarray(obs, np.float32).reshape(-1)))
        obs, reward, terminated, truncated, _ = env.step(action + trainer.info.action_start)
        length, total, done = length + 1, total + float(reward), terminated or truncated
        if frames is not None:
            frames.append(env.render())
    return length, total


def _seeds(seed: int, run: int, episodes: int) -> list[int]:
    return [int(s) for s in np.random.SeedSequence([seed, run]).generate_state(episodes)]


def lengths_returns(trainer: Any, params: list[Any], episodes: int, seed: int):
    """Arrays [runs, episodes] of greedy episode lengths and returns."""
    env = trainer.make_env()
    out = np.array([[_episode(trainer, p, env, s, None) for s in _seeds(seed, r, episodes)]
                    for r, p in enumerate(params)], dtype=np.float64)
    env.close()
    return out[..., 0], out[..., 1]


def frames(trainer: Any, params: Any, run: int, seed: int) -> list[np.ndarray]:
    """The rgb_array frames of one greedy episode of `run`, first observation to last."""
    env = trainer.make_env(render_mode="rgb_array")
    shown: list[np.ndarray] = []
    _episode(trainer, params, env, _seeds(seed, run, 1)[0], shown)
    env.close()
    return shown
