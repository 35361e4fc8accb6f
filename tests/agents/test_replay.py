"""Replay memory wrap-around and sampling (with and without replacement); the epsilon schedules."""

import itertools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy import stats

from gymlab.agents.dqn import loop as dqn
from gymlab.agents.dqn import replay
from gymlab.configs import presets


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


def _filled(capacity, n):
    """A memory of `capacity` holding transitions 1..n (action i, obs i, next obs i + 1)."""
    memory = replay.memory_init(capacity, (2,))
    for i in range(1, n + 1):
        memory = _add(memory, i)
    return memory


def test_sampling_only_from_filled_slots_and_consistent_rows():
    batch = replay.memory_sample(_filled(100, 5), jax.random.PRNGKey(0), 1000, replacement=True)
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


def _samples(size, k, capacity, draws, small=None, seed=0):
    keys = jax.random.split(jax.random.PRNGKey(seed), draws)
    f = jax.jit(jax.vmap(lambda key: replay.sample_distinct(key, jnp.int32(size), k, capacity, small)))
    return np.asarray(f(keys))


@pytest.mark.parametrize("size, capacity", [(128, 10_000), (129, 10_000), (512, 10_000), (513, 10_000),
                                            (10_000, 10_000), (128, 200), (200, 200)])
def test_without_replacement_draws_distinct_filled_slots(size, capacity):
    out = _samples(size, 128, capacity, 50)
    assert out.shape == (50, 128) and out.min() >= 0 and out.max() < size
    assert all(len(set(row)) == 128 for row in out.tolist())
    if size == 128:  # every slot, each run in its own order
        assert (all(sorted(row) == list(range(128)) for row in out.tolist())
                and len({tuple(r) for r in out.tolist()}) == 50)


@pytest.mark.parametrize("small", [None, 0])  # None: the shuffle below 4k; 0: the redraw of duplicates
def test_without_replacement_is_uniform_over_ordered_samples(small):
    """Like random.sample: all 5*4*3 = 60 ordered 3-samples of 5 slots equally likely (chi-square)."""
    out = _samples(5, 3, 8, 30_000, small)
    codes = out[:, 0] * 25 + out[:, 1] * 5 + out[:, 2]
    counts = np.bincount(codes, minlength=125)
    valid = [a * 25 + b * 5 + c for a, b, c in itertools.permutations(range(5), 3)]
    assert counts.sum() == counts[valid].sum()  # only ordered samples of distinct slots
    assert stats.chisquare(counts[valid]).pvalue > 1e-3


def test_redraw_of_duplicates_is_uniform_over_subsets_when_many_collide():
    """4 of 12 slots, drawn by redrawing duplicates (collisions in ~40% of first draws): each of the 495
    subsets equally likely, and each slot position uniform over the 12 values."""
    out = _samples(12, 4, 12, 60_000, small=0, seed=1)
    subsets = np.sort(out, axis=1) @ (12 ** np.arange(4))
    index = {s: i for i, s in enumerate(sorted(
        np.asarray(list(itertools.combinations(range(12), 4))) @ (12 ** np.arange(4))))}
    counts = np.bincount([index[s] for s in subsets.tolist()], minlength=len(index))
    assert len(index) == 495 and stats.chisquare(counts).pvalue > 1e-3
    for j in range(4):
        assert stats.chisquare(np.bincount(out[:, j], minlength=12)).pvalue > 1e-3


def test_without_replacement_is_reproducible_and_keyed():
    a, b = _samples(1000, 128, 10_000, 2), _samples(1000, 128, 10_000, 2)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a[0], a[1])


def test_memory_sample_without_replacement_keeps_rows_together():
    batch = replay.memory_sample(_filled(300, 200), jax.random.PRNGKey(3), 128, replacement=False)
    a = np.asarray(batch["action"])
    assert len(set(a.tolist())) == 128 and a.min() >= 1 and a.max() <= 200
    np.testing.assert_array_equal(batch["next_obs"][:, 0], a + 1)


def test_the_study_samples_as_the_tutorial():
    assert dqn.Config().sample_replacement is False
    sources = next(r for r in presets.list_presets() if r["preset"] == "study" and r["algo"] == "dqn")["sources"]
    assert "random.sample" in sources["sample_replacement"]


@pytest.mark.slow
@pytest.mark.parametrize("n", [1, 2, 3, 7, 128, 255, 256, 1000, 9_999, 10_000, 65_535, 65_536, 65_537, 100_000,
                               12_345_678, 2**30, 2**31 - 1])
def test_randint_below_draws_the_bits_of_jax_randint(n):
    """The Barrett remainder gives jax.random.randint's integers exactly (the trainers' bits depend on it),
    across spans where randint's uint32 products wrap around (n > 2^16) and at powers of two."""
    keys = jax.random.split(jax.random.PRNGKey(n), 8)
    ours = jax.jit(jax.vmap(lambda k, m: replay.randint_below(k, (4096,), m), in_axes=(0, None)))
    theirs = jax.jit(jax.vmap(lambda k, m: jax.random.randint(k, (4096,), 0, m), in_axes=(0, None)))
    np.testing.assert_array_equal(ours(keys, jnp.int32(n)), theirs(keys, jnp.int32(n)))


def test_barrett_remainder_is_exact_at_the_edges():
    x = np.concatenate([np.array([0, 1, 2**16 - 1, 2**16, 2**31, 2**32 - 2, 2**32 - 1], np.uint32),
                        np.random.default_rng(0).integers(0, 2**32, 100_000, dtype=np.uint32)])
    for d in (1, 2, 3, 7, 65_535, 65_537, 10_000, 2**31 - 1, 2**31 + 1, 4_294_967_291, 2**32 - 1):
        d32 = jnp.uint32(d)
        got = jax.jit(replay._rem)(jnp.asarray(x), d32, jnp.uint32(0xFFFFFFFF) // d32)
        np.testing.assert_array_equal(got, x % np.uint32(d))
