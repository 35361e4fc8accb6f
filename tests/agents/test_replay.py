"""Replay memory wrap-around and sampling; the epsilon schedules."""

import jax
import jax.numpy as jnp
import numpy as np

from gymlab.agents import dqn, replay


def _add(memory, i):
    return replay.memory_add(memory, {
        "obs": jnp.full((2,), i, jnp.float32), "action": i, "reward": float(i),
        "next_obs": jnp.full((2,), i + 1, jnp.float32), "terminated": i % 2 == 0, "truncated": False,
    })


def test_memory_wraps_around_overwriting_the_oldest():
    memory = replay.memory_init(3, (2,))
    for i in range(5):
        memory = _add(memory, i)
    # slots: 0 <- 0, 1 <- 1, 2 <- 2, then 0 <- 3, 1 <- 4
    np.testing.assert_array_equal(memory["action"], [3, 4, 2])
    np.testing.assert_array_equal(memory["next_obs"][:, 0], [4, 5, 3])
    np.testing.assert_array_equal(memory["terminated"], [False, True, True])
    assert int(memory["pos"]) == 2 and int(memory["size"]) == 3


def test_sampling_only_from_filled_slots_and_consistent_rows():
    memory = replay.memory_init(100, (2,))
    for i in range(1, 6):
        memory = _add(memory, i)
    batch = replay.memory_sample(memory, jax.random.PRNGKey(0), 1000)
    a = np.asarray(batch["action"])
    assert set(a.tolist()) == {1, 2, 3, 4, 5}  # never the empty slots (action 0)
    np.testing.assert_array_equal(batch["obs"][:, 0], a)
    np.testing.assert_array_equal(batch["reward"], a.astype(np.float32))
    np.testing.assert_array_equal(batch["next_obs"][:, 1], a + 1)
    counts = np.bincount(a, minlength=6)[1:]
    assert counts.min() > 150  # roughly uniform: 200 expected each


def test_exponential_epsilon_is_the_studys():
    cfg = dqn.Config()
    np.testing.assert_allclose(cfg.epsilon(0), 0.9)
    np.testing.assert_allclose(cfg.epsilon(1), 0.9 * 0.999, rtol=1e-6)
    np.testing.assert_allclose(cfg.epsilon(1000), 0.9 * 0.999**1000, rtol=1e-5)
    # 0.9 * 0.999^t reaches 0.05 after ln(0.05/0.9)/ln(0.999) = 2888.4 steps, then stays there
    assert float(cfg.epsilon(2888)) > 0.05
    np.testing.assert_allclose(cfg.epsilon(2889), 0.05)
    np.testing.assert_allclose(cfg.epsilon(10**6), 0.05)


def test_linear_epsilon():
    cfg = dqn.Config(eps_schedule="linear", eps_start=1.0, eps_end=0.1, eps_linear_steps=100)
    np.testing.assert_allclose([cfg.epsilon(s) for s in (0, 50, 100, 1000)], [1.0, 0.55, 0.1, 0.1], rtol=1e-6)
