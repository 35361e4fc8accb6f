"""The Gymnasium classes: env checker, seeding, pickling, invalid actions, stepping past the end."""

import pickle
import subprocess
import sys
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import gymlab.envs  # registers gymlab/*
from gymlab.envs.gym_acrobot import AcrobotEnv

IDS = ["gymlab/CartPole-v0", "gymlab/CartPole-v1", "gymlab/Acrobot-v1"]


def make(env_id, **kwargs):
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", ".*is out of date", DeprecationWarning)
        return gymnasium.make(env_id, **kwargs)


@pytest.mark.parametrize("env_id", IDS)
def test_check_env_passes_with_warnings_as_errors(env_id, monkeypatch):
    pytest.importorskip("pygame")
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")  # the "human" render check opens a window
    env = make(env_id)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # As in Gymnasium's own check_env tests: the deprecation of every "-v0" id that has a "-v1",
        # and the advice about CartPole's unbounded velocities (Gymnasium's spaces, kept on purpose).
        warnings.filterwarnings("ignore", ".*is out of date", DeprecationWarning)
        warnings.filterwarnings("ignore", ".*A Box observation space (minimum|maximum) value is -?infinity")
        check_env(env.unwrapped)
    env.close()


def test_registration_is_idempotent_and_has_the_specs():
    gymlab.envs.register_gymnasium()
    spec = gymnasium.spec("gymlab/CartPole-v0")
    assert (spec.max_episode_steps, spec.reward_threshold) == (200, 195.0)
    assert gymnasium.spec("gymlab/CartPole-v1").max_episode_steps == 500
    acrobot = gymnasium.spec("gymlab/Acrobot-v1")
    assert (acrobot.max_episode_steps, acrobot.reward_threshold) == (500, -100.0)


def test_gymlab_does_not_import_gymnasiums_classic_control():
    code = "import sys, gymlab.envs, gymnasium; gymnasium.make('gymlab/CartPole-v1').reset(seed=0); " \
        "print(any('classic_control' in m for m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"


def rollout(env, seed, steps=60):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for t in range(steps):
        obs, reward, terminated, truncated, _ = env.step(t % env.action_space.n)
        out.append(obs)
        if terminated or truncated:
            obs, _ = env.reset()
            out.append(obs)
    return np.array(out)


@pytest.mark.parametrize("env_id", IDS)
def test_same_seed_same_episode_other_seed_other_start(env_id):
    a, b = make(env_id), make(env_id)
    np.testing.assert_array_equal(rollout(a, 3), rollout(b, 3))
    assert not np.array_equal(a.reset(seed=1)[0], b.reset(seed=2)[0])


@pytest.mark.parametrize("env_id", IDS)
def test_pickling_keeps_the_state(env_id):
    env = make(env_id)
    env.reset(seed=0)
    env.step(0)
    clone = pickle.loads(pickle.dumps(env))
    np.testing.assert_array_equal(clone.unwrapped.state, env.unwrapped.state)
    np.testing.assert_array_equal(clone.step(1)[0], env.step(1)[0])


@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize("action", [-1, 3, 0.0, 1.5, "1", None, np.array([1]), np.float32(1)])
def test_invalid_actions_raise(env_id, action):
    env = make(env_id).unwrapped
    env.reset(seed=0)
    if action == 3 and env_id.endswith("Acrobot-v1"):
        action = 4
    with pytest.raises(gymnasium.error.InvalidAction):
        env.step(action)


@pytest.mark.parametrize("action", [1, np.int64(1), np.array(1, dtype=np.int32), True])
def test_integer_actions_of_every_kind_are_accepted(action):
    env = make("gymlab/CartPole-v0").unwrapped
    env.reset(seed=0)
    env.step(action)


def test_step_before_reset_raises():
    with pytest.raises(gymnasium.error.ResetNeeded):
        make("gymlab/CartPole-v0").unwrapped.step(0)


def test_stepping_after_termination_warns_once_and_gives_zero_reward():
    env = make("gymlab/CartPole-v1").unwrapped
    env.reset(seed=0)
    terminated, reward = False, None
    while not terminated:
        _, reward, terminated, _, _ = env.step(1)
    assert reward == 1.0
    with pytest.warns(UserWarning, match="already returned terminated = True"):
        _, reward, terminated, _, _ = env.step(1)
    assert terminated and reward == 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert env.step(1)[1] == 0.0


def test_reset_options_set_the_bounds():
    env = make("gymlab/CartPole-v0")
    obs, _ = env.reset(seed=0, options={"low": 0.2, "high": 0.3})
    assert ((obs >= 0.2) & (obs <= 0.3)).all()
    with pytest.raises(ValueError):
        env.reset(options={"low": "a lot"})


def test_bad_constructor_arguments_raise():
    with pytest.raises(ValueError):
        make("gymlab/CartPole-v0", kinematics_integrator="rk4")
    with pytest.raises(ValueError):
        AcrobotEnv(render_mode="ascii")
