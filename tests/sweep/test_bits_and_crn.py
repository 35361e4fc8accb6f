"""A cell of a sweep is bit for bit `gymlab train` with the cell's values; all cells share run keys;
a second sweep over other values of one compile group compiles the same program."""

from __future__ import annotations

import numpy as np
import pytest
from exp_helpers import assert_same_results
from sweep_helpers import DQN_SETS, RF_SETS

from gymlab.configs.experiment import parse_set, resolve_config
from gymlab.experiments import runner
from gymlab.store import results
from gymlab.sweeps import run as sweep

pytestmark = pytest.mark.slow  # a module-wide fixture trains for many seconds

CASES = {
    "dqn": ("lr", ["1e-3", "3e-4"], DQN_SETS),
    "reinforce": ("lr_policy", ["1e-3", "4e-3"], RF_SETS),
}


@pytest.fixture(scope="module", params=sorted(CASES))
def swept(request, tmp_path_factory):
    algo = request.param
    key, values, extra = CASES[algo]
    out = tmp_path_factory.mktemp(f"sweep-{algo}")
    sets = parse_set(extra) + [("runs", "2"), ("episodes", "4")]
    made = sweep.run_sweep(algo, "CartPole-v0", out, grid={key: values}, overrides=sets, progress=False, quiet=True)
    return algo, key, values, sets, out, made


def test_each_cell_equals_train_with_its_values(swept, tmp_path):
    algo, key, values, sets, out, made = swept
    for value in values:
        cfg = resolve_config(algo, "CartPole-v0", overrides=sets + [(key, value)])
        runner.run_experiment(cfg, tmp_path / value, progress=False, quiet=True)
        cell = out / "cells" / f"{key}={float(value):.6g}"
        assert results.load(cell).config == cfg.to_dict()  # the cell folder holds train's very config
        assert_same_results(tmp_path / value, cell)


def test_every_cell_uses_the_same_run_keys(swept):
    algo, key, values, _, out, made = swept
    rows = made["rows"]
    assert sorted(rows["cell"].unique()) == sorted(f"{key}={float(v):.6g}" for v in values)
    assert rows.groupby("cell")["run"].apply(list).map(tuple).nunique() == 1
    if algo == "reinforce":  # episode 0 is played before any update: same key, same episode in every cell
        firsts = [results.load(out / "cells" / c).records.query("episode == 0")["length"].to_numpy()
                  for c in rows["cell"].unique()]
        assert np.array_equal(firsts[0], firsts[1]) and firsts[0][0] != firsts[0][1]


def test_rerun_of_a_complete_sweep_trains_nothing_and_gives_the_same_table(swept, monkeypatch):
    algo, key, values, sets, out, made = swept
    from gymlab.configs import algorithms

    monkeypatch.setattr(algorithms, "batched", lambda t: pytest.fail("trained again"))
    again = sweep.run_sweep(algo, "CartPole-v0", out, grid={key: values}, overrides=sets, progress=False, quiet=True)
    assert again["rows"].equals(made["rows"]) and again["ranking"] == made["ranking"]


def test_other_values_of_a_group_lower_to_the_same_program():
    """The compiled chunk's HLO (the persistent cache's key) does not depend on the numeric values."""
    import jax

    from gymlab.agents.core import batch
    from gymlab.agents.dqn import loop as dqn
    from gymlab.configs import algorithms

    texts = []
    for lr, gamma in ((1e-3, 0.99), (3.7e-4, 0.5)):
        trainer = dqn.make_trainer(dqn.Config(lr=lr, gamma=gamma, hidden=(8,), batch_size=8, memory_size=64),
                                   "CartPole-v0")
        bt = batch.BatchedTrainer(trainer)
        carries = bt.init(algorithms.run_keys(0, 2))
        bt.run_episodes(carries, 1)  # builds the jitted chunk
        texts.append(bt._runs[1].lower(carries).as_text())
        assert "3.7e-04" not in texts[-1] and "3.700000e-04" not in texts[-1]
    assert texts[0] == texts[1]
    assert jax.device_count() >= 1
