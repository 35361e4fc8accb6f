"""REINFORCE: the compiled episode (rollout scan, masked update) against plain Python loops."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gymlab import agents
from gymlab.agents.core import networks
from gymlab.agents.reinforce import loop as reinforce


@pytest.fixture(scope="module")
def trainer():
    return reinforce.make_trainer(reinforce.Config(gamma=0.9, optimizer="sgd", lr_policy=0.01, lr_value=0.02),
                                  "CartPole-v0")


@pytest.mark.slow
def test_rollout_scan_equals_python_loop(trainer):
    carry = trainer.init(agents.run_key(0, 0))
    key = jax.random.PRNGKey(5)
    obs_s, act_s, rew_s, mask_s = jax.jit(trainer.rollout)(carry["policy"], key)
    env, params = trainer.env, trainer.env_params
    k_reset, k_steps = jax.random.split(key)
    obs, state = env.reset(k_reset, params)
    rows = []
    for k in jax.random.split(k_steps, trainer.max_steps):
        k_act, k_env = jax.random.split(k)
        action = jax.random.categorical(k_act, networks.mlp_apply(carry["policy"], obs))
        next_obs, state, reward, term, trunc, _ = env.step_env(k_env, state, action, params)
        rows.append((obs, action, reward))
        obs = next_obs
        if term or trunc:
            break
    n = len(rows)
    assert int(mask_s.sum()) == n and bool(mask_s[:n].all())
    np.testing.assert_allclose(obs_s[:n], np.stack([r[0] for r in rows]), rtol=1e-6, atol=1e-6)
    np.testing.assert_array_equal(act_s[:n], [int(r[1]) for r in rows])
    np.testing.assert_array_equal(rew_s[:n], [float(r[2]) for r in rows])
    assert not np.asarray(obs_s[n:]).any() and not np.asarray(rew_s[n:]).any()


def _python_loop_gradients(trainer, policy, value, obs, action, reward, n):
    """The book's per-step quantities, one step at a time: sum_t of the gradients of
    -gamma^t delta_t ln pi(A_t|S_t) (delta held fixed) and of delta_t^2 / 2."""
    gamma = trainer.config.gamma
    g, returns = 0.0, [0.0] * n
    for t in reversed(range(n)):
        g = float(reward[t]) + gamma * g
        returns[t] = g
    apply = networks.mlp_apply
    gp = jax.tree.map(jnp.zeros_like, policy)
    gv = jax.tree.map(jnp.zeros_like, value)
    for t in range(n):
        delta = returns[t] - float(apply(value, obs[t])[0])
        step_p = jax.grad(lambda p: -(gamma**t) * delta * jax.nn.log_softmax(apply(p, obs[t]))[action[t]])(policy)
        step_v = jax.grad(lambda w: 0.5 * (returns[t] - apply(w, obs[t])[0]) ** 2)(value)
        gp = jax.tree.map(jnp.add, gp, step_p)
        gv = jax.tree.map(jnp.add, gv, step_v)
    return gp, gv


@pytest.mark.slow
def test_episode_update_equals_python_loop_and_ignores_padding(trainer):
    carry = trainer.init(agents.run_key(0, 1))
    traj = jax.jit(trainer.rollout)(carry["policy"], jax.random.PRNGKey(2))
    obs, action, reward, mask = traj
    n = int(mask.sum())
    assert 3 < n < trainer.max_steps
    new, _, _ = jax.jit(trainer.update)(carry, traj)
    gp, gv = _python_loop_gradients(trainer, carry["policy"], carry["value"], obs, action, reward, n)
    c = trainer.config
    for got, start, grad in ((new["policy"], carry["policy"], gp), (new["value"], carry["value"], gv)):
        lr = c.lr_policy if got is new["policy"] else c.lr_value
        expected = jax.tree.map(lambda p, g: p - lr * g, start, grad)
        for a, b in zip(jax.tree.leaves(got), jax.tree.leaves(expected)):
            np.testing.assert_allclose(a, b, rtol=1e-4, atol=1e-6)
    # padding rows filled with junk (and a junk reward) change nothing
    pad = ~mask[:, None]
    junk = (jnp.where(pad, 7.0, obs), jnp.where(mask, action, 1), jnp.where(mask, reward, 3.0), mask)
    other, _, _ = jax.jit(trainer.update)(carry, junk)
    for a, b in zip(jax.tree.leaves((new["policy"], new["value"])), jax.tree.leaves((other["policy"], other["value"]))):
        np.testing.assert_allclose(a, b, rtol=1e-6, atol=1e-7)


def test_gamma_t_factor_can_be_switched_off():
    on = reinforce.make_trainer(reinforce.Config(gamma=0.5), "CartPole-v0")
    off = reinforce.make_trainer(reinforce.Config(gamma=0.5, discount_policy_gradient=False), "CartPole-v0")
    carry = on.init(agents.run_key(0, 2))
    traj = jax.jit(on.rollout)(carry["policy"], jax.random.PRNGKey(0))
    a = on.episode_losses(carry["policy"], carry["value"], *traj)
    b = off.episode_losses(carry["policy"], carry["value"], *traj)
    assert float(a[0]) != float(b[0])
    np.testing.assert_allclose(a[1], b[1])
