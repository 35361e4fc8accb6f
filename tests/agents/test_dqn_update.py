"""The DQN update's options against hand-computed values: Double DQN target, linear lr decay."""

import jax.numpy as jnp
import numpy as np
import pytest

from gymlab.agents.core import trainer as base
from gymlab.agents.dqn import loop as dqn


def _nets():
    """Q(s) = [0, 1] online and [5, 3] target for every s (hidden layer of 2, one unit always 1)."""
    hidden = {"w": jnp.zeros((4, 2)), "b": jnp.array([1.0, 0.0])}
    online = {"layer_0": hidden, "layer_1": {"w": jnp.array([[0.0, 1.0], [0.0, 0.0]]), "b": jnp.zeros(2)}}
    target = {"layer_0": hidden, "layer_1": {"w": jnp.array([[5.0, 3.0], [0.0, 0.0]]), "b": jnp.zeros(2)}}
    return online, target


@pytest.mark.parametrize("double_q, expected", [(False, 5.5), (True, 3.5)])
def test_double_q_lets_the_online_net_pick_the_next_action(double_q, expected):
    trainer = dqn.make_trainer(dqn.Config(gamma=1.0, hidden=(2,), double_q=double_q), "CartPole-v0")
    batch = {"obs": jnp.ones((1, 4)), "action": jnp.array([0]), "reward": jnp.array([1.0]),
             "next_obs": jnp.ones((1, 4)), "terminated": jnp.array([False]), "truncated": jnp.array([False])}
    # q_sa = 0; target 1 + max(5, 3) = 6 -> huber(6) = 5.5; double: 1 + Q'(s', argmax Q(s')) = 1 + 3 -> 3.5
    np.testing.assert_allclose(trainer.td_loss(*_nets(), batch), expected)


def test_linear_lr_decay():
    opt = base.make_optimizer("sgd", 1.0, lr_end=0.0, lr_decay_updates=4)
    params = jnp.zeros(())
    state = opt.init(params)
    steps = []
    for _ in range(6):
        update, state = opt.update(jnp.ones(()), state, params)
        steps.append(float(update))
    np.testing.assert_allclose(steps, [-1.0, -0.75, -0.5, -0.25, 0.0, 0.0])


def test_lr_decay_validation():
    with pytest.raises(ValueError, match="lr_end must be in"):
        dqn.Config(lr=1e-3, lr_end=1e-2)
