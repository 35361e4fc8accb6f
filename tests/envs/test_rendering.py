"""Rendering: frames of the right shape and dtype, no effect on the dynamics, a clear missing-extra error."""

import sys
import warnings

import gymnasium
import jax
import numpy as np
import pytest

from gymlab import envs
from gymlab.envs import rendering

SHAPES = {"CartPole-v0": (400, 600, 3), "Acrobot-v1": (500, 500, 3)}


def make(env_id, **kwargs):
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", ".*is out of date", DeprecationWarning)
        return gymnasium.make(env_id, **kwargs)


@pytest.fixture(autouse=True)
def headless(monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")


def episode(env, render):
    obs, _ = env.reset(seed=0)
    frames, observations = [], [obs]
    for t in range(30):
        obs, *_ = env.step(t % 2)
        observations.append(obs)
        if render:
            frames.append(env.render())
    return np.array(observations), frames


@pytest.mark.parametrize("env_id", SHAPES)
def test_rgb_array_frames_and_no_effect_on_the_dynamics(env_id):
    pytest.importorskip("pygame")
    env = make(f"gymlab/{env_id}", render_mode="rgb_array")
    with_frames, frames = episode(env, render=True)
    without, _ = episode(make(f"gymlab/{env_id}"), render=False)
    np.testing.assert_array_equal(with_frames, without)
    frame = frames[-1]
    assert frame.shape == SHAPES[env_id] and frame.dtype == np.uint8
    assert (frame != 255).any() and not np.array_equal(frames[0], frames[-1])
    # The pure helper draws the same picture from the state vector.
    np.testing.assert_array_equal(envs.render_frame(env_id, env.unwrapped.state), frame)
    env.close()
    env.close()


@pytest.mark.parametrize("env_id", SHAPES)
def test_render_frame_from_jax_state_and_observation(env_id):
    pytest.importorskip("pygame")
    env, params = envs.make(env_id)
    obs, state = env.reset(jax.random.key(0), params)
    for _ in range(8):
        obs, state, *_ = env.step(jax.random.key(1), state, 0, params)
    from_state = envs.render_frame(env_id, state)
    from_obs = envs.render_frame(env_id, obs)
    assert from_state.shape == SHAPES[env_id] and from_state.dtype == np.uint8
    # obs is float32 (and Acrobot's angles come back through atan2): at most a few edge pixels differ.
    assert (from_state != from_obs).any(axis=-1).mean() < 0.002


def test_human_mode_draws_in_a_window():
    pytest.importorskip("pygame")
    env = make("gymlab/CartPole-v1", render_mode="human")
    env.reset(seed=0)
    assert env.step(0)[0].shape == (4,) and env.render() is None
    env.close()


def test_render_without_mode_warns():
    env = make("gymlab/Acrobot-v1")
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.render() is None


def test_missing_pygame_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "pygame", None)  # makes `import pygame` fail
    with pytest.raises(gymnasium.error.DependencyNotInstalled, match=r'pip install "gymlab\[render\]"'):
        rendering.render_frame("CartPole-v0", np.zeros(4))
    env = make("gymlab/CartPole-v0", render_mode="rgb_array")
    env.reset(seed=0)  # stepping works without pygame; only drawing needs it
    env.step(0)
    with pytest.raises(gymnasium.error.DependencyNotInstalled, match="gymlab"):
        env.render()


def test_render_frame_rejects_other_ids():
    with pytest.raises(ValueError, match="Acrobot-v1"):
        envs.render_frame("Pendulum-v1", np.zeros(3))
