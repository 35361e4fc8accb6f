"""Trainer contract: records, validity flag, resume from a saved carry, independence, batching."""

import io

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gymlab import agents
from gymlab.agents.core import batch
from gymlab.agents.dqn import loop as dqn
from gymlab.agents.reinforce import loop as reinforce

ENV = "CartPole-v0"


@pytest.fixture(scope="module", params=["reinforce", "dqn"])
def trainer(request):
    return agents.get(request.param).make_trainer(agents.get(request.param).Config(), ENV)


def _save_load(carry):
    """The carry through an npz file, the way the runner stores it: plain numeric arrays only."""
    leaves, treedef = jax.tree.flatten(carry)
    assert all(np.asarray(x).dtype.kind in "biuf" for x in leaves)
    buf = io.BytesIO()
    np.savez(buf, *[np.asarray(x) for x in leaves])
    buf.seek(0)
    loaded = np.load(buf, allow_pickle=False)
    return jax.tree.unflatten(treedef, [jnp.asarray(loaded[f"arr_{i}"]) for i in range(len(leaves))])


def _equal(a, b):
    return all(np.array_equal(x, y, equal_nan=True) for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b)))


@pytest.mark.slow
def test_records_follow_the_contract(trainer):
    carry, rec = trainer.run_episodes(trainer.init(agents.run_key(0, 0)), 12)
    expected = {"length": "int32", "return": "float32", "cum_steps": "int32", "loss": "float32",
                "value_mean": "float32", "finite": "bool"}
    if isinstance(trainer, dqn.DQNTrainer):
        expected["epsilon"] = "float32"
    assert {k: str(v.dtype) for k, v in rec.items()} == expected
    assert all(v.shape == (12,) for v in rec.values())
    np.testing.assert_array_equal(rec["cum_steps"], np.cumsum(rec["length"]))
    np.testing.assert_array_equal(rec["return"], rec["length"])  # CartPole: +1 per step
    assert int(carry["cum_steps"]) == int(rec["cum_steps"][-1]) and bool(rec["finite"].all())
    assert np.isfinite(rec["value_mean"]).all()
    if isinstance(trainer, dqn.DQNTrainer):
        np.testing.assert_allclose(rec["epsilon"], trainer.config.epsilon(rec["cum_steps"]))
        learned = rec["cum_steps"] >= 128  # the memory holds a batch: losses from then on
        assert np.isnan(rec["loss"][~learned]).all() and np.isfinite(rec["loss"][learned]).all()
    else:
        assert np.isfinite(rec["loss"]).all()


@pytest.mark.slow
def test_non_finite_parameters_are_flagged_and_stay_flagged(trainer):
    carry = trainer.init(agents.run_key(0, 0))
    name = "policy" if isinstance(trainer, reinforce.ReinforceTrainer) else "online"
    carry[name]["layer_0"]["w"] = carry[name]["layer_0"]["w"].at[0, 0].set(jnp.nan)
    carry, rec = trainer.run_episodes(carry, 3)
    assert not rec["finite"].any()
    carry[name] = jax.tree.map(jnp.nan_to_num, carry[name])
    _, rec = trainer.run_episodes(carry, 2)
    assert not rec["finite"].any()


def test_resume_from_saved_carry_is_bit_identical(trainer):
    carry = trainer.init(agents.run_key(1, 0))
    c1, r1 = trainer.run_episodes(carry, 6)
    c2, r2 = trainer.run_episodes(c1, 6)
    d1, s1 = trainer.run_episodes(_save_load(carry), 6)
    d2, s2 = trainer.run_episodes(_save_load(d1), 6)
    assert _equal((r1, r2, c2), (s1, s2, d2))


def test_runs_are_independent(trainer):
    a, b = trainer.init(agents.run_key(0, 0)), trainer.init(agents.run_key(0, 1))
    assert not _equal(trainer.policy_params(a), trainer.policy_params(b))
    _, ra = trainer.run_episodes(a, 10)
    _, rb = trainer.run_episodes(b, 10)
    assert not np.array_equal(ra["length"], rb["length"])


def test_map_groups_is_lax_map_for_one_item_or_several():
    def fn(x):
        return {"y": jnp.tanh(x["a"] @ x["b"]) * 0.3 + 0.1, "n": x["n"] + 1}

    rng = np.random.default_rng(0)
    for n in (1, 3):
        xs = {"a": jnp.asarray(rng.normal(size=(n, 4, 8)), jnp.float32),
              "b": jnp.asarray(rng.normal(size=(n, 8, 2)), jnp.float32), "n": jnp.arange(n)}
        got = jax.jit(lambda xs: batch.map_groups(fn, xs))(xs)
        want = jax.lax.map(fn, xs)
        assert jax.tree.map(jnp.shape, got) == jax.tree.map(jnp.shape, want)  # the spare item is dropped
        np.testing.assert_allclose(got["y"], want["y"], rtol=1e-6)
        np.testing.assert_array_equal(got["n"], np.arange(1, n + 1))


@pytest.mark.slow
def test_a_device_holding_one_run_gives_the_bits_of_a_device_holding_several():
    # This small DQN's run 0 rounded differently with 1 run per device than with 2 or 4 on an AVX2 EPYC
    # before the device loop kept a spare item (agents/core/batch.py: map_groups).
    trainer = dqn.make_trainer(dqn.Config(hidden=(32,), batch_size=16, memory_size=256, lr=1e-3), ENV)
    keys = jnp.stack([agents.run_key(7, i) for i in range(8)])
    bt = batch.BatchedTrainer(trainer)
    first = lambda tree: jax.tree.map(lambda x: x[0], tree)  # noqa: E731
    in_eight = first(bt.run_episodes(bt.init(keys), 6))
    for runs in (1, 2):
        assert _equal(first(bt.run_episodes(bt.init(keys[:runs]), 6)), in_eight), f"{runs} runs"


@pytest.mark.slow
def test_same_run_same_bits_in_any_batch(trainer):
    # 4 runs over 2 devices; 1, 3 and 20 runs are padded (under vmap: to whole groups per device, so
    # 20 runs are 2 groups per device where 1, 3 and 4 runs are one)
    keys = jnp.stack([agents.run_key(7, i) for i in range(20)])
    bt = batch.BatchedTrainer(trainer)
    c4, r4 = bt.run_episodes(bt.init(keys[:4]), 8)
    in_batch = jax.tree.map(lambda x: x[3], (c4, r4))
    for sel in ([3], [2, 0, 3], list(range(19, -1, -1))):
        c, r = bt.run_episodes(bt.init(keys[jnp.array(sel)]), 8)
        assert _equal(jax.tree.map(lambda x: x[sel.index(3)], (c, r)), in_batch)
    alone_c, alone_r = trainer.run_episodes(trainer.init(keys[3]), 8)
    if trainer.batch_mode == "map":
        assert _equal((alone_c, alone_r), in_batch)  # lax.map: the very same program per run
    else:
        # vmap batches the matmuls, which changes float rounding against the unbatched program:
        # episodes agree, parameters to float32 rounding (documented in agents/core/batch.py).
        np.testing.assert_array_equal(alone_r["length"], in_batch[1]["length"])
        for x, y in zip(jax.tree.leaves(alone_c["policy"]), jax.tree.leaves(in_batch[0]["policy"])):
            np.testing.assert_allclose(x, y, rtol=1e-4, atol=1e-6)


@pytest.mark.slow
def test_runs_in_blocks_give_the_bits_of_one_call(trainer):
    # 13 runs in blocks of 4 (DQN) or 10 (REINFORCE, whole vmap groups): whole blocks, then a padded rest
    keys = jnp.stack([agents.run_key(11, i) for i in range(13)])
    whole = batch.BatchedTrainer(trainer)
    blocks = batch.BatchedTrainer(trainer, block_runs=4)
    assert blocks.block == (4 if trainer.batch_mode == "map" else 10)
    expected = whole.run_episodes(whole.run_episodes(whole.init(keys), 3)[0], 3)
    got = blocks.run_episodes(blocks.run_episodes(blocks.init(keys), 3)[0], 3)
    assert _equal(got, expected)
    # one program per shape: the block's and the rest's (padded to the devices; under vmap to whole groups)
    shapes = {blocks.block, blocks._padded_size(13 % blocks.block)}
    assert [f._cache_size() for f in blocks._runs.values()] == [len(shapes)]


def test_the_chunk_program_compiles_once_for_any_input_layout():
    # init's carries, a chunk's own outputs and a checkpoint's host arrays lie out differently; each
    # layout used to cost a compile of the same program
    trainer = dqn.make_trainer(dqn.Config(hidden=(8,), batch_size=4, memory_size=16), ENV)
    bt = batch.BatchedTrainer(trainer)
    carries, _ = bt.run_episodes(bt.init(jnp.stack([agents.run_key(3, i) for i in range(2)])), 1)
    carries, _ = bt.run_episodes(carries, 1)
    bt.run_episodes(jax.device_get(carries), 1)
    assert bt._runs[1]._cache_size() == 1


@pytest.mark.slow
def test_make_train_and_greedy_action(trainer):
    algo = agents.get("dqn" if isinstance(trainer, dqn.DQNTrainer) else "reinforce")
    params, rec = algo.make_train(trainer.config, ENV, 4)(agents.run_key(0, 0))
    assert rec["length"].shape == (4,)
    obs = jnp.zeros((5, 4))
    actions = trainer.greedy_action(params, obs)
    assert actions.shape == (5,) and set(np.asarray(actions).tolist()) <= {0, 1}
    assert trainer.greedy_action(params, obs[0]).shape == ()


@pytest.mark.slow
def test_reinforce_acrobot_run_has_the_same_bits_with_5_or_20_runs():
    # Acrobot's 6-wide input is where vmaps of different widths rounded differently (before fixed groups)
    from gymlab.configs.presets import get_preset

    trainer = agents.get("reinforce").make_trainer(get_preset("reinforce", "Acrobot-v1"), "Acrobot-v1")
    bt = batch.BatchedTrainer(trainer)
    keys = jnp.stack([agents.run_key(0, i) for i in range(20)])
    few = bt.run_episodes(bt.init(keys[:5]), 30)
    many = bt.run_episodes(bt.init(keys), 30)
    assert _equal(jax.tree.map(lambda x: x[:5], many), few)
