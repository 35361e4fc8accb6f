"""Host-loop training on real Gymnasium envs: seeded and independent runs, exact resume, learning."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from conftest import keys, tree_equal
from gymlab import agents
from gymlab.agents.host import trainers as hostloop
from gymlab.store import files as _io
from gymlab.store import trees as _trees

ENV = "gymnasium:CartPole-v0"
pytestmark = pytest.mark.filterwarnings("ignore:.*CartPole-v0 is out of date")


@pytest.fixture(scope="module", params=["reinforce", "dqn"])
def host(request):
    cfg = agents.get(request.param).Config(**({"batch_size": 16} if request.param == "dqn" else {}))
    return hostloop.make_trainer(cfg, ENV).batched()


def _through_a_checkpoint(carry, path):
    """The carry written and read back the way the runner's checkpoint does (safetensors)."""
    _io.write_arrays(path, _trees.flatten(jax.device_get(carry)))
    return jax.tree.map(jnp.asarray, _trees.restore_like(carry, _io.read_arrays(path)[0], str(path)))


@pytest.mark.slow
def test_chunks_and_a_saved_carry_resume_bit_identically(host, tmp_path):
    whole, rec = host.run_episodes(host.init(keys(0, 1)), 6)
    part, first = host.run_episodes(host.init(keys(0, 1)), 2)
    part, second = host.run_episodes(_through_a_checkpoint(part, tmp_path / "state.safetensors"), 4)
    assert tree_equal(whole, part)
    for k in rec:
        np.testing.assert_array_equal(rec[k], np.concatenate([first[k], second[k]], axis=1), err_msg=k)


@pytest.mark.slow
def test_runs_are_seeded_and_independent_of_the_batch(host):
    _, three = host.run_episodes(host.init(keys(0, 1, 2)), 3)
    _, alone = host.run_episodes(host.init(keys(2)), 3)
    for k in three:
        np.testing.assert_array_equal(three[k][2], alone[k][0], err_msg=k)
    assert not np.array_equal(three["length"][0], three["length"][1])
    assert (three["cum_steps"] == np.cumsum(three["length"], axis=1)).all()


def test_records_follow_the_contract(host):
    carry, rec = host.run_episodes(host.init(keys(0, 1)), 3)
    expected = set(host.trainer.record_keys)
    assert set(rec) == expected and all(v.shape == (2, 3) for v in rec.values())
    assert rec["length"].dtype == np.int32 and rec["finite"].dtype == np.bool_
    assert np.allclose(rec["return"], rec["length"])  # CartPole: +1 a step
    params = host.policy_params(carry)
    obs = np.zeros((host.trainer.obs_dim,), np.float32)
    one = jax.tree.map(lambda x: x[0], params)
    assert int(host.trainer.greedy_action(one, obs)) in (0, 1)


@pytest.mark.slow
def test_single_run_api_matches_the_batch(host):
    t = host.trainer
    carry, rec = t.run_episodes(t.init(agents.run_key(0, 1)), 2)
    _, batch_rec = host.run_episodes(host.init(keys(1)), 2)
    np.testing.assert_array_equal(rec["length"], batch_rec["length"][0])


@pytest.mark.slow
def test_reinforce_learns_gymnasium_cartpole():
    cfg = agents.get("reinforce").Config()
    host = hostloop.make_trainer(cfg, ENV).batched()
    _, rec = host.run_episodes(host.init(keys(0, 1)), 400)
    first, last = rec["length"][:, :30].mean(), rec["length"][:, -50:].mean()
    assert rec["finite"].all()
    assert last > 4 * first and last > 120, (first, last)
