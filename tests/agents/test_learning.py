"""Learning on small budgets that fit CI: a few runs, thresholds far above a random policy.

A uniformly random policy keeps CartPole-v0 up for about 22 steps on average.
"""

import jax.numpy as jnp
import numpy as np
import pytest

from gymlab import agents
from gymlab.agents.core import batch
from gymlab.configs import presets

pytestmark = pytest.mark.slow


def _train(algo, preset, runs, episodes):
    cfg = presets.get_preset(algo, "CartPole-v0", preset)
    bt = batch.BatchedTrainer(agents.get(algo).make_trainer(cfg, "CartPole-v0"))
    keys = jnp.stack([agents.run_key(0, i) for i in range(runs)])
    _, rec = bt.run_episodes(bt.init(keys), episodes)
    assert bool(np.asarray(rec["finite"]).all())
    return np.asarray(rec["length"])


def test_reinforce_study_learns_cartpole():
    # measured (seed 0): last-100 means 163.7, 128.4, 127.7, 119.2
    lengths = _train("reinforce", "study", runs=4, episodes=300)
    late = lengths[:, -100:].mean(axis=1)  # episodes 201-300
    assert late.mean() > 90, late
    assert late.min() > 60, late


def test_dqn_tuned_learns_cartpole():
    # measured (seed 0): last-30 means 199.2, 200.0 with the tuned preset of docs/tuning.md (200.0, 200.0 with
    # its Huber loss in place of the squared error; 89.4, 113.9 with the Huber loss and the lr decay over 60000
    # updates in place of 40000; 108.3, 126.5 with gymlab 0.3.0's tuned preset)
    lengths = _train("dqn", "tuned", runs=2, episodes=150)
    late = lengths[:, -30:].mean(axis=1)  # episodes 121-150
    assert late.mean() > 60, late
    assert late.min() > 40, late
