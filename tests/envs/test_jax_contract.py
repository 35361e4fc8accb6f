"""The pure env contract of docs/architecture.md: jit, vmap, scan, auto-reset, time limit, seeds."""

import pickle

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gymlab import envs

ENV_IDS = ["CartPole-v0", "CartPole-v1", "Acrobot-v1"]


def balance(obs):
    """A linear controller that keeps CartPole's pole up for good."""
    return (10 * obs[2] + 2 * obs[3] + 0.5 * obs[0] + obs[1] > 0).astype(jnp.int32)


def rollout(env, params, policy, key, steps):
    """Auto-resetting rollout of `steps` steps under `lax.scan`."""

    def body(carry, k):
        obs, state = carry
        k_act, k_step = jax.random.split(k)
        action = policy(obs, k_act)
        obs, state, reward, terminated, truncated, info = env.step(k_step, state, action, params)
        out = (obs, state, reward, terminated, truncated, info["final_obs"])
        return (obs, state), out

    key_reset, key_run = jax.random.split(key)
    obs, state = env.reset(key_reset, params)
    return obs, jax.lax.scan(body, (obs, state), jax.random.split(key_run, steps))[1]


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_make_gives_sizes_and_spec_time_limit(env_id):
    env, params = envs.make(env_id)
    assert params.max_steps_in_episode == envs.get_spec(env_id).max_episode_steps
    obs, state = env.reset(jax.random.key(0), params)
    assert obs.shape == env.observation_shape and obs.dtype == jnp.float32
    assert isinstance(env.num_actions, int) and env.num_actions == {"C": 2, "A": 3}[env_id[0]]
    assert int(state.time) == 0


def test_make_rejects_unknown_ids_and_fields():
    with pytest.raises(ValueError, match="CartPole-v0"):
        envs.make("Pendulum-v1")
    with pytest.raises(TypeError):
        envs.make("CartPole-v0", no_such_field=1.0)


@pytest.mark.slow
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_jit_vmap_scan_and_autoreset_final_obs(env_id):
    env, params = envs.make(env_id)

    def random_policy(obs, key):
        return jax.random.randint(key, (), 0, env.num_actions)

    run = jax.jit(jax.vmap(lambda k: rollout(env, params, random_policy, k, 520)))
    first, (obs, state, reward, term, trunc, final) = run(jax.random.split(jax.random.key(1), 3))
    assert obs.shape == (3, 520, *env.observation_shape) and reward.dtype == jnp.float32
    assert term.dtype == jnp.bool_ and trunc.dtype == jnp.bool_
    done = np.asarray(term | trunc)
    assert done.any() and not (np.asarray(term) & np.asarray(trunc)).any()
    # Not done: final_obs is obs; done: obs is a fresh start and final_obs is not.
    np.testing.assert_array_equal(np.asarray(final)[~done], np.asarray(obs)[~done])
    assert (np.asarray(state.time)[done] == 0).all()
    bound = params.reset_bound
    if env_id.startswith("CartPole"):
        assert (np.abs(np.asarray(obs)[done]) <= bound).all()
        assert (np.abs(np.asarray(final)[np.asarray(term)]).max(-1) > bound).all()
    # The step before a reset is the previous observation of the episode's last step.
    prev = np.concatenate([np.asarray(first)[:, None], np.asarray(obs)[:, :-1]], axis=1)
    assert not np.array_equal(prev[done], np.asarray(final)[done])


@pytest.mark.slow
@pytest.mark.parametrize("env_id, limit", [("CartPole-v0", 200), ("CartPole-v1", 500)])
def test_truncation_at_exactly_the_time_limit(env_id, limit):
    env, params = envs.make(env_id)
    _, (_, state, _, term, trunc, _) = jax.jit(
        lambda k: rollout(env, params, lambda o, _: balance(o), k, 2 * limit + 5)
    )(jax.random.key(3))
    assert not np.asarray(term).any()
    np.testing.assert_array_equal(np.flatnonzero(np.asarray(trunc)), [limit - 1, 2 * limit - 1])
    assert int(state.time[limit - 2]) == limit - 1 and int(state.time[limit - 1]) == 0


def test_acrobot_reward_and_goal_termination():
    env, params = envs.make("Acrobot-v1")
    # Torque against the first link's swing pumps energy: reaches the goal in ~70-140 steps.
    def pump(obs, key):
        return jnp.where(obs[4] > 0, 0, 2)

    _, (_, state, reward, term, trunc, _) = jax.jit(
        lambda k: rollout(env, params, pump, k, 500)
    )(jax.random.key(0))
    term, reward = np.asarray(term), np.asarray(reward)
    assert term.any() and not np.asarray(trunc).any()
    np.testing.assert_array_equal(reward[term], 0.0)
    np.testing.assert_array_equal(reward[~term], -1.0)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_same_key_same_episode_other_key_other_start(env_id):
    env, params = envs.make(env_id)
    reset = jax.jit(env.reset)
    a, _ = reset(jax.random.key(5), params)
    b, _ = reset(jax.random.key(5), params)
    c, _ = reset(jax.random.key(6), params)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_step_env_does_not_reset():
    env, params = envs.make("CartPole-v0")
    obs, state = env.reset(jax.random.key(0), params)
    for _ in range(60):  # always push right: the episode ends, step_env keeps going
        obs, state, _, term, _, info = env.step_env(jax.random.key(0), state, 1, params)
    assert bool(term) and int(state.time) == 60
    np.testing.assert_array_equal(info["final_obs"], obs)


def test_params_are_pytrees_and_vmappable():
    env, params = envs.make("CartPole-v0")
    gravities = jnp.array([9.8, 20.0])
    batched = params.replace(gravity=gravities)
    axes = jax.tree.map(lambda _: None, params).replace(gravity=0)
    _, state = env.reset(jax.random.key(0), params)
    out = jax.vmap(env.step_env, in_axes=(None, None, None, axes))(jax.random.key(0), state, 1, batched)
    assert out[0].shape == (2, 4) and not np.array_equal(out[0][0], out[0][1])


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_params_and_states_pickle(env_id):
    env, params = envs.make(env_id)
    _, state = env.reset(jax.random.key(0), params)
    env2, params2, state2 = pickle.loads(pickle.dumps((env, params, state)))
    assert env2 == env and params2 == params
    jax.tree.map(np.testing.assert_array_equal, state2, state)


def test_semi_implicit_integrator_differs_from_euler():
    env, euler = envs.make("CartPole-v0")
    _, semi = envs.make("CartPole-v0", kinematics_integrator="semi-implicit")
    _, state = env.reset(jax.random.key(0), euler)
    a = env.step_env(jax.random.key(0), state, 1, euler)[1]
    b = env.step_env(jax.random.key(0), state, 1, semi)[1]
    assert float(a.x_dot) == float(b.x_dot) and float(a.x) != float(b.x)


def test_acrobot_torque_noise_changes_the_dynamics():
    env, params = envs.make("Acrobot-v1")
    _, noisy = envs.make("Acrobot-v1", torque_noise_max=0.5)
    _, state = env.reset(jax.random.key(0), params)
    a = env.step_env(jax.random.key(1), state, 1, params)[0]
    b = env.step_env(jax.random.key(1), state, 1, noisy)[0]
    c = env.step_env(jax.random.key(2), state, 1, noisy)[0]
    assert not np.array_equal(a, b) and not np.array_equal(b, c)
