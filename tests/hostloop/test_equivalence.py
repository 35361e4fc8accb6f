"""The host loop and the compiled path make the same updates from the same transitions.

`jax_backed` serves gymlab's JAX CartPole through the Gymnasium API, reset with the key the compiled
path would use, so both paths see identical transitions: every record and every parameter must agree
bit for bit after several episodes, updates included.
"""

import jax_backed
import numpy as np
import pytest

from conftest import keys, tree_equal
from gymlab import agents
from gymlab.agents.core import batch
from gymlab.agents.host import trainers as hostloop

CONFIGS = {
    "reinforce": agents.get("reinforce").Config(),
    # small batches so that many updates happen within a few episodes
    "dqn": agents.get("dqn").Config(batch_size=16, memory_size=500, eps_decay=0.99),
}


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["reinforce", "dqn"])
def test_same_records_and_parameters_as_the_compiled_path(algo):
    cfg, run_keys = CONFIGS[algo], keys(0, 1, 2)
    compiled = batch.BatchedTrainer(agents.get(algo).make_trainer(cfg, "CartPole-v0"))
    c_carry, c_rec = compiled.run_episodes(compiled.init(run_keys), 6)
    host = hostloop.make_trainer(cfg, jax_backed.register()).batched()
    h_carry, h_rec = host.run_episodes(host.init(run_keys), 6)

    assert set(h_rec) == set(c_rec)
    for k in c_rec:
        np.testing.assert_array_equal(h_rec[k], np.asarray(c_rec[k]), err_msg=k)
    # everything the agent holds; DQN's env_state/obs are the env's (a reset key on the host side)
    agent_keys = [k for k in c_carry if k not in ("env_state", "obs")]
    assert tree_equal({k: h_carry[k] for k in agent_keys}, {k: c_carry[k] for k in agent_keys})
    if algo == "dqn":
        assert np.isfinite(c_rec["loss"][:, -1]).all()  # updates did happen
        assert int(c_carry["memory"]["size"][0]) == int(c_rec["cum_steps"][0, -1])


@pytest.mark.slow
def test_dqn_time_limit_truncation_is_stored_as_the_compiled_path_stores_it():
    # CartPole-v0 with a 12-step limit: most episodes end by truncation, which must not stop bootstrapping
    name = "hostloop-test/JaxCartPoleShort-v0"
    import gymnasium

    if name not in gymnasium.registry:
        gymnasium.register(name, entry_point=jax_backed.JaxBackedEnv, max_episode_steps=12,
                           kwargs={"max_steps": 12}, disable_env_checker=True)
    cfg = CONFIGS["dqn"]
    trainer = agents.get("dqn").make_trainer(cfg, "CartPole-v0")
    trainer.env_params = trainer.env_params.replace(max_steps_in_episode=12)
    compiled = batch.BatchedTrainer(trainer)
    c_carry, c_rec = compiled.run_episodes(compiled.init(keys(0, 1)), 5)
    host = hostloop.make_trainer(cfg, f"gymnasium:{name}").batched()
    h_carry, h_rec = host.run_episodes(host.init(keys(0, 1)), 5)
    np.testing.assert_array_equal(h_rec["length"], np.asarray(c_rec["length"]))
    assert (h_rec["length"] == 12).any()
    memory = h_carry["memory"]
    assert np.asarray(memory["truncated"]).any()
    assert not (np.asarray(memory["truncated"]) & np.asarray(memory["terminated"])).any()
    assert tree_equal(h_carry["memory"], c_carry["memory"])
    assert tree_equal(h_carry["online"], c_carry["online"])
