"""The optimized loops of the trainers against the straightforward reference loops, bit for bit."""

import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gymlab import agents  # noqa: E402
from gymlab.agents.core import batch
from gymlab.agents.dqn import loop as dqn
from gymlab.agents.reinforce import loop as reinforce  # noqa: E402
from gymlab.agents.reinforce import losses
from gymlab.configs import presets  # noqa: E402

sys.path.insert(0, str(Path(__file__).parent))
import reference_loops  # noqa: E402


def _assert_same_bits(a, b):
    la, lb = jax.tree.leaves(a), jax.tree.leaves(b)
    assert len(la) == len(lb)
    for x, y in zip(la, lb):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))


def test_returns_while_loop_equals_reverse_scan():
    r = jax.random.normal(jax.random.PRNGKey(0), (50,))
    for n in (0, 1, 17, 50):
        mask = jnp.arange(50) < n
        for gamma in (1.0, 0.99):
            _assert_same_bits(jax.jit(losses.discounted_returns, static_argnums=2)(r, mask, gamma),
                              reference_loops.scan_returns(r, mask, gamma))


@pytest.mark.slow
@pytest.mark.parametrize("env_id,episodes", [("CartPole-v0", 12), ("Acrobot-v1", 4)])
def test_reinforce_while_loop_equals_fixed_scan_batched_and_resumed(env_id, episodes):
    cfg = presets.get_preset("reinforce", env_id, "study")
    fast = batch.BatchedTrainer(reinforce.make_trainer(cfg, env_id))
    ref = batch.BatchedTrainer(reference_loops.ScanReinforceTrainer(cfg, env_id))
    keys = jnp.stack([agents.run_key(3, i) for i in range(7)])  # 7 runs: groups of 5 with padding
    want = ref.run_episodes(ref.init(keys), episodes)
    got = fast.run_episodes(fast.init(keys), episodes)
    lengths = np.asarray(want[1]["length"])
    assert len(set(lengths.ravel().tolist())) > 3  # episodes of different lengths share a vmap group
    _assert_same_bits(got, want)
    # resumed in two calls: the same bits as one call
    half, first = fast.run_episodes(fast.init(keys), episodes // 2)
    rest, second = fast.run_episodes(half, episodes - episodes // 2)
    _assert_same_bits((rest, jax.tree.map(lambda a, b: jnp.concatenate([a, b], 1), first, second)), want)


@pytest.mark.slow
@pytest.mark.parametrize("env_id,episodes", [("CartPole-v0", 15), ("Acrobot-v1", 1)])
def test_dqn_loop_equals_reference_loop(env_id, episodes):
    """A few hundred steps (Acrobot: a truncated 500-step episode) of 3 runs, then NaN params."""
    cfg = presets.get_preset("dqn", env_id, "study")
    fast = batch.BatchedTrainer(dqn.make_trainer(cfg, env_id))
    ref = batch.BatchedTrainer(reference_loops.EveryStepCheckDQNTrainer(cfg, env_id))
    keys = jnp.stack([agents.run_key(1, i) for i in range(3)])
    want = ref.run_episodes(ref.init(keys), episodes)
    got = fast.run_episodes(fast.init(keys), episodes)
    assert int(np.asarray(want[0]["cum_steps"]).min()) >= 200
    _assert_same_bits(got, want)
    broken = dict(want[0], online=jax.tree.map(lambda x: x.at[1].set(jnp.nan), want[0]["online"]))
    got, want = fast.run_episodes(broken, 2), ref.run_episodes(broken, 2)
    assert not np.asarray(want[1]["finite"])[1].any() and np.asarray(want[1]["finite"])[0].all()
    _assert_same_bits(got, want)


def test_unrolled_threefry_draws_the_same_bits_as_jaxs_rolled_cpu_lowering():
    """_jax_setup.unroll_threefry (set by conftest's configure) changes the kernels, not the numbers."""
    from functools import partial

    from jax._src.interpreters import mlir
    from jax._src.random import threefry2x32 as threefry

    from gymlab import _jax_setup

    def draws(key):  # the kinds of draw the trainers make
        k1, k2, k3 = jax.random.split(key, 3)
        return (jax.random.uniform(k1, (2,)), jax.random.randint(k2, (128,), 0, 9_999),
                jax.random.categorical(k3, jnp.zeros(3)), jax.random.fold_in(key, 7))

    keys = jax.random.split(jax.random.PRNGKey(4), 50)
    unrolled = jax.jit(jax.vmap(draws))(keys)
    rolled_rule = mlir.lower_fun(partial(threefry._threefry2x32_lowering, use_rolled_loops=True), multiple_results=True)
    mlir.register_lowering(threefry.threefry2x32_p, rolled_rule, platform="cpu")
    try:
        rolled_fn = jax.jit(jax.vmap(lambda k: draws(k)))  # a new function: traced and lowered again
        text = rolled_fn.lower(keys).as_text()
        rolled = rolled_fn(keys)
    finally:
        _jax_setup.unroll_threefry()
    assert "while" in text  # the rolled lowering was the one used
    assert "while" not in jax.jit(jax.vmap(lambda k: draws(k))).lower(keys).as_text()
    _assert_same_bits(unrolled, rolled)
