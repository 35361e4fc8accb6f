"""PPO's trainer: the per-episode records of vector envs, chunks that keep the bits, the pure pieces."""

import io

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gymlab import agents
from gymlab.agents.core import batch
from gymlab.agents.ppo import Config, losses
from gymlab.agents.ppo import loop as ppo

SMALL = Config(num_envs=3, num_steps=16, update_epochs=2, num_minibatches=2, lr=1e-3)


@pytest.fixture(scope="module")
def trainer():
    return agents.get("ppo").make_trainer(SMALL, "CartPole-v1")


def _equal(a, b):
    return all(np.array_equal(x, y, equal_nan=True) for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b)))


def _save_load(carry):
    leaves, treedef = jax.tree.flatten(carry)
    buf = io.BytesIO()
    np.savez(buf, *[np.asarray(x) for x in leaves])
    buf.seek(0)
    loaded = np.load(buf, allow_pickle=False)
    return jax.tree.unflatten(treedef, [jnp.asarray(loaded[f"arr_{i}"]) for i in range(len(leaves))])


def test_records_of_vector_envs(trainer):
    carry, rec = trainer.run_episodes(trainer.init(agents.run_key(0, 0)), 30)
    assert set(rec) == set(trainer.record_keys) and all(v.shape == (30,) for v in rec.values())
    steps = np.asarray(rec["cum_steps"])
    assert (steps % SMALL.num_envs == 0).all() and (np.diff(steps) >= 0).all()
    # every recorded step was stepped, and the last episode ended within the last rollout
    assert np.asarray(rec["length"]).sum() <= int(carry["cum_steps"])
    assert int(carry["cum_steps"]) - steps[-1] < SMALL.batch_size
    np.testing.assert_array_equal(rec["return"], rec["length"])  # CartPole: +1 per step
    assert int(carry["iteration"]) == int(carry["cum_steps"]) // SMALL.batch_size
    for k in ("loss", "value_mean", "entropy", "approx_kl", "clip_frac"):
        assert np.isfinite(rec[k]).all(), k
    assert (np.asarray(rec["entropy"]) <= np.log(2) + 1e-6).all() and bool(rec["finite"].all())


def test_chunks_keep_the_bits(trainer):
    """7 + 1 + 12 episodes (the pending queue carries what a rollout finished beyond a chunk, through a
    saved and loaded carry) equal 20 at once, records and carry."""
    start = trainer.init(agents.run_key(1, 0))
    whole_c, whole_r = trainer.run_episodes(start, 20)
    c, r1 = trainer.run_episodes(start, 7)
    c, r2 = trainer.run_episodes(_save_load(c), 1)
    c, r3 = trainer.run_episodes(c, 12)
    joined = jax.tree.map(lambda *x: jnp.concatenate(x), r1, r2, r3)
    assert _equal(joined, whole_r) and _equal(c, whole_c)


def test_a_call_served_from_the_pending_queue_runs_no_iteration(trainer):
    c = trainer.init(agents.run_key(2, 0))
    for _ in range(10):  # one episode at a time until a rollout has finished more than asked
        c, _ = trainer.run_episodes(c, 1)
        if int(c["pending_count"]) > 0:
            break
    waiting = int(c["pending_count"])
    assert waiting > 0
    after, rec = trainer.run_episodes(c, waiting)
    assert int(after["iteration"]) == int(c["iteration"]) and int(after["pending_count"]) == 0
    assert _equal(after["params"], c["params"]) and rec["length"].shape == (waiting,)


def test_same_key_same_bits_other_key_other_bits(trainer):
    a = trainer.run_episodes(trainer.init(agents.run_key(3, 0)), 10)
    b = trainer.run_episodes(trainer.init(agents.run_key(3, 0)), 10)
    c = trainer.run_episodes(trainer.init(agents.run_key(3, 1)), 10)
    assert _equal(a, b) and not np.array_equal(a[1]["length"], c[1]["length"])


@pytest.mark.slow
def test_batched_runs_equal_the_same_runs_in_other_batches(trainer):
    keys = jnp.stack([agents.run_key(7, i) for i in range(6)])
    bt = batch.BatchedTrainer(trainer)
    c6, r6 = bt.run_episodes(bt.init(keys), 8)
    c1, r1 = bt.run_episodes(bt.init(keys[4:5]), 8)
    assert _equal(jax.tree.map(lambda x: x[4], (c6, r6)), jax.tree.map(lambda x: x[0], (c1, r1)))


def test_greedy_action_and_policy_params(trainer):
    carry = trainer.init(agents.run_key(0, 0))
    params = trainer.policy_params(carry)
    assert set(params) == {"actor", "critic"}
    actions = trainer.greedy_action(params, jnp.zeros((5, 4)))
    assert actions.shape == (5,) and set(np.asarray(actions).tolist()) <= {0, 1}


def test_orthogonal_init_as_cleanrl(trainer):
    params = trainer.init(agents.run_key(0, 0))["params"]
    w0 = np.asarray(params["actor"]["layer_0"]["w"])  # [4, 64]: orthonormal rows, times sqrt(2)
    np.testing.assert_allclose(w0 @ w0.T, 2.0 * np.eye(4), atol=1e-5)
    out = np.asarray(params["actor"]["layer_2"]["w"])  # [64, 2]: orthonormal columns, times 0.01
    np.testing.assert_allclose(out.T @ out, 1e-4 * np.eye(2), atol=1e-8)
    assert not np.asarray(params["critic"]["layer_0"]["b"]).any()


def test_gae_equals_a_plain_loop():
    rng = np.random.default_rng(0)
    T, N, gamma, lam = 9, 3, 0.97, 0.9
    reward, value = rng.normal(size=(T, N)).astype(np.float32), rng.normal(size=(T, N)).astype(np.float32)
    done, next_value = rng.random((T, N)) < 0.3, rng.normal(size=N).astype(np.float32)
    adv, ret = losses.gae(jnp.asarray(reward), jnp.asarray(value), jnp.asarray(done), jnp.asarray(next_value),
                          gamma, lam)
    expected, running = np.zeros((T, N)), np.zeros(N)
    for t in reversed(range(T)):
        v_next = next_value if t == T - 1 else value[t + 1]
        delta = reward[t] + gamma * v_next * (1 - done[t]) - value[t]
        running = delta + gamma * lam * (1 - done[t]) * running
        expected[t] = running
    np.testing.assert_allclose(adv, expected, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(ret, expected + value, rtol=1e-5, atol=1e-6)


def test_clipped_surrogate_and_value_loss_by_hand():
    new, old = jnp.log(jnp.array([0.5, 0.9, 0.2])), jnp.log(jnp.array([0.5, 0.6, 0.4]))
    adv = jnp.array([1.0, 2.0, -1.0])  # ratios 1, 1.5, 0.5
    pg, kl, frac = losses.clipped_surrogate(new, old, adv, 0.2, normalize=False)
    # per sample max(-A r, -A clip(r)): -1, max(-3, -2.4) = -2.4, max(0.5, 0.8) = 0.8
    np.testing.assert_allclose(pg, (-1.0 - 2.4 + 0.8) / 3, rtol=1e-6)
    assert float(frac) == pytest.approx(2 / 3) and float(kl) > 0
    v_loss = losses.value_loss(jnp.array([1.0, 3.0]), jnp.array([0.0, 2.9]), jnp.array([2.0, 2.0]), 0.2, True)
    # clipped values 0.2 and 3.0: max((1-2)^2, (0.2-2)^2) = 3.24, max(1, 1) = 1
    np.testing.assert_allclose(v_loss, 0.5 * (3.24 + 1.0) / 2, rtol=1e-6)


def test_lr_annealing_is_cleanrls_per_iteration_fraction(trainer):
    carry = trainer.init(agents.run_key(0, 0))
    iterations = SMALL.anneal_timesteps // SMALL.batch_size
    assert float(trainer.anneal_fraction(carry)) == 1.0
    later = dict(carry, iteration=jnp.int32(iterations // 4))
    assert float(trainer.anneal_fraction(later)) == pytest.approx(0.75)
    assert float(trainer.anneal_fraction(dict(carry, iteration=jnp.int32(2 * iterations)))) == 0.0


@pytest.mark.parametrize("bad, message", [
    ({"num_minibatches": 5}, "num_minibatches"),
    ({"num_envs": 0}, "num_envs"),
    ({"gae_lambda": 1.5}, "gae_lambda"),
    ({"num_steps": 2.5}, "num_steps"),
])
def test_bad_values_are_refused_by_name(bad, message):
    with pytest.raises(ValueError, match=message):
        Config(**bad)


def test_ppo_has_no_host_loop_and_says_so_before_any_folder(tmp_path):
    import subprocess
    import sys

    with pytest.raises(ValueError, match="ppo has no host loop for gymnasium:CartPole-v1"):
        agents.get("ppo").make_trainer(Config(), "gymnasium:CartPole-v1")
    code = "import sys; from gymlab.cli import main; sys.argv = ['gymlab'] + sys.argv[1:]; main()"
    done = subprocess.run([sys.executable, "-c", code, "train", "ppo", "gymnasium:CartPole-v1", "--runs", "1",
                           "--episodes", "2", "--out", str(tmp_path / "out")], capture_output=True, text=True)
    assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert "ppo has no host loop" in done.stderr and not (tmp_path / "out").exists()


def test_record_keys_are_the_contract_plus_update_statistics():
    assert ppo.PPOTrainer.record_keys[-3:] == ("entropy", "approx_kl", "clip_frac")
