"""The learning rules against hand-computed values."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gymlab.agents.core import networks
from gymlab.agents.dqn import losses as dqn_losses
from gymlab.agents.reinforce import losses as rf_losses


def test_discounted_returns_by_hand_and_padding_ignored():
    r = jnp.array([1.0, 2.0, 3.0, 99.0, 99.0])
    mask = jnp.array([True, True, True, False, False])
    g = rf_losses.discounted_returns(r, mask, 0.5)
    # G_2 = 3, G_1 = 2 + 0.5*3 = 3.5, G_0 = 1 + 0.5*3.5 = 2.75
    np.testing.assert_allclose(g, [2.75, 3.5, 3.0, 0.0, 0.0])
    np.testing.assert_allclose(rf_losses.discounted_returns(r, mask, 1.0), [6.0, 5.0, 3.0, 0.0, 0.0])


def test_reinforce_losses_and_gradients_on_a_tiny_episode():
    # A policy with one logit per action and no state: theta = [0, 0] -> pi = (1/2, 1/2).
    gamma = 0.5
    actions = jnp.array([0, 1, 0])
    returns = jnp.array([3.0, 2.0, 1.0])
    value = jnp.array([1.0, 1.0, 1.0])  # delta = (2, 1, 0)
    mask = jnp.array([True, True, True])

    def policy_loss(theta, discount_t):
        log_prob = jax.nn.log_softmax(theta)[actions]
        return rf_losses.reinforce_losses(log_prob, value, returns, mask, gamma, discount_t)[0]

    theta = jnp.zeros(2)
    # loss = -sum_t gamma^t delta_t ln pi(a_t) = -(1*2 + 0.5*1 + 0.25*0) * ln(1/2)
    np.testing.assert_allclose(policy_loss(theta, True), 2.5 * np.log(2), rtol=1e-6)
    # grad ln pi(a) wrt theta = onehot(a) - pi: a=0 -> (1/2, -1/2), a=1 -> (-1/2, 1/2)
    # grad loss = -(2 * (1/2, -1/2) + 0.5 * 1 * (-1/2, 1/2)) = (-0.75, 0.75)
    np.testing.assert_allclose(jax.grad(policy_loss)(theta, True), [-0.75, 0.75], rtol=1e-6)
    # without gamma^t: -(2 * (1/2, -1/2) + 1 * (-1/2, 1/2)) = (-0.5, 0.5)
    np.testing.assert_allclose(jax.grad(policy_loss)(theta, False), [-0.5, 0.5], rtol=1e-6)

    def value_loss(w):
        v = w * jnp.ones(3)
        return rf_losses.reinforce_losses(jnp.zeros(3), v, returns, mask, gamma, True)[1]

    # value_loss = sum delta^2 / 2 = (4 + 1 + 0) / 2; d/dw = -sum delta = -3 (the book's w-step is +alpha*3)
    np.testing.assert_allclose(value_loss(1.0), 2.5)
    np.testing.assert_allclose(jax.grad(value_loss)(1.0), -3.0)


def test_reinforce_entropy_bonus_by_hand_and_padding_ignored():
    # pi = softmax(theta); H = -sum_a pi_a ln pi_a. At theta = (0, 0), H = ln 2 and dH/dtheta = 0 (a maximum);
    # at theta = (ln 3, 0), pi = (3/4, 1/4) and dH/dtheta_0 = -pi_0 pi_1 ln(pi_0 / pi_1) = -(3/16) ln 3.
    mask = jnp.array([True, True, False])

    def policy_loss(theta, coef):
        log_pi = jnp.tile(jax.nn.log_softmax(theta), (3, 1))
        entropy = -jnp.sum(jnp.exp(log_pi) * log_pi, axis=1)
        zeros = jnp.zeros(3)
        return rf_losses.reinforce_losses(log_pi[:, 0], zeros, zeros, mask, 1.0, True, entropy, coef)[0]

    # delta = 0, so the loss is -coef * (two valid steps) * H; the padding step adds nothing
    np.testing.assert_allclose(policy_loss(jnp.zeros(2), 0.1), -0.2 * np.log(2), rtol=1e-6)
    np.testing.assert_allclose(jax.grad(policy_loss)(jnp.zeros(2), 0.1), [0.0, 0.0], atol=1e-7)
    theta = jnp.array([np.log(3.0), 0.0])
    expected = -0.1 * 2 * -(3 / 16) * np.log(3)
    np.testing.assert_allclose(jax.grad(policy_loss)(theta, 0.1), [expected, -expected], rtol=1e-5)
    assert policy_loss(theta, 0.0) == 0.0


def test_reinforce_padding_steps_do_not_change_losses():
    log_prob = jnp.array([-0.1, -0.7, -2.0, -5.0])
    value = jnp.array([0.5, 0.2, 0.1, 40.0])
    returns = jnp.array([2.0, 1.0, 0.0, 0.0])
    full = rf_losses.reinforce_losses(log_prob[:2], value[:2], returns[:2], jnp.array([True, True]), 1.0, True)
    padded = rf_losses.reinforce_losses(log_prob, value, returns, jnp.array([True, True, False, False]), 1.0, True)
    np.testing.assert_allclose(full, padded)


@pytest.mark.parametrize("bootstrap, expected", [(True, [1.0, 2.8, 2.8]), (False, [1.0, 2.8, 1.0])])
def test_td_target_bootstraps_through_truncation_only_when_asked(bootstrap, expected):
    reward = jnp.array([1.0, 1.0, 1.0])
    q_next = jnp.array([2.0, 2.0, 2.0])
    terminated = jnp.array([True, False, False])
    truncated = jnp.array([False, False, True])
    y = dqn_losses.td_target(reward, q_next, terminated, truncated, 0.9, bootstrap)
    np.testing.assert_allclose(y, expected, rtol=1e-6)


def test_huber_matches_smooth_l1():
    x = jnp.array([-3.0, -1.0, -0.5, 0.0, 0.5, 2.0])
    np.testing.assert_allclose(dqn_losses.huber(x), [2.5, 0.5, 0.125, 0.0, 0.125, 1.5])


def test_soft_update():
    target = {"w": jnp.array([0.0, 10.0])}
    online = {"w": jnp.array([1.0, 0.0])}
    out = dqn_losses.soft_update(target, online, 0.25)
    np.testing.assert_allclose(out["w"], [0.25, 7.5])
    np.testing.assert_allclose(dqn_losses.soft_update(target, online, 1.0)["w"], online["w"])


def test_mlp_init_like_pytorch_and_flops():
    p = networks.mlp_init(jax.random.PRNGKey(0), (4, 64, 2))
    assert p["layer_0"]["w"].shape == (4, 64) and p["layer_1"]["b"].shape == (2,)
    assert float(jnp.abs(p["layer_0"]["w"]).max()) <= 0.5 and float(jnp.abs(p["layer_1"]["w"]).max()) <= 1 / 8
    assert networks.mlp_apply(p, jnp.zeros((7, 4))).shape == (7, 2)
    assert networks.mlp_matmul_flops((4, 64, 2), 10) == 2 * 10 * (4 * 64 + 64 * 2)
