"""The runner with the fake algorithm: the folder layout, resume after Ctrl-C, refusals."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
import yaml
from exp_helpers import assert_same_results, snapshot

from gymlab.configs.experiment import resolve_config
from gymlab.errors import GymlabError, TrainingInterrupted
from gymlab.experiments.runner import folder_status, run_experiment
from gymlab.store import results

COLUMNS = ["run", "episode", "length", "return", "cum_steps", "loss", "value_mean", "finite", "epsilon"]


def fake_config(**overrides):
    pairs = [("runs", "3"), ("episodes", "10"), ("chunk_episodes", "3")] + [(k, str(v)) for k, v in overrides.items()]
    return resolve_config("fake", "CartPole-v0", overrides=pairs)


def run(config, out):
    return run_experiment(config, out, progress=False, quiet=True)


def test_a_complete_folder_has_the_documented_files(fake, tmp_path):
    out = run(fake_config(), tmp_path / "exp")
    assert sorted(p.name for p in out.iterdir()) == [".gymlab.lock", "config.yaml", "continuation.safetensors",
                                                     "metadata.json", "params", "records.parquet", "summary.json"]
    assert yaml.safe_load((out / "config.yaml").read_text()) == fake_config().to_dict()
    meta = json.loads((out / "metadata.json").read_text())
    assert meta["status"] == "complete" and meta["seed"] == 0 and meta["episodes_done"] == 10
    assert {"gymlab", "jax", "gymnasium", "python"} <= meta["versions"].keys()
    assert meta["wall_time_s"] > 0 and meta["compile_time_s"] >= 0 and "cpu" in meta["machine"]
    records = pd.read_parquet(out / "records.parquet")
    assert list(records.columns) == COLUMNS and len(records) == 30
    assert records["run"].tolist() == [r for r in range(3) for _ in range(10)]
    assert records["episode"].tolist() == list(range(10)) * 3
    assert records["finite"].dtype == bool and records["length"].dtype == np.int32
    assert (records.groupby("run")["cum_steps"].diff().dropna() > 0).all()
    assert sorted(p.name for p in (out / "params").iterdir()) == [f"run_00{i}.safetensors" for i in range(3)]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["runs"] == 3 and summary["episodes"] == 10
    assert folder_status(out) == "complete"


def test_runs_are_independent_and_depend_on_the_seed(fake, tmp_path):
    a = results.load(run(fake_config(), tmp_path / "a")).records
    b = results.load(run(fake_config(seed=1), tmp_path / "b")).records
    lengths = a.pivot(index="episode", columns="run", values="length")
    assert not lengths[0].equals(lengths[1])
    assert not a["length"].equals(b["length"])


def test_ctrl_c_saves_finished_chunks_and_resume_is_bit_identical(fake, tmp_path):
    reference = run(fake_config(), tmp_path / "reference")

    def interrupt(chunk):
        if chunk == 2:
            raise KeyboardInterrupt

    fake.before_chunk = interrupt
    with pytest.raises(TrainingInterrupted, match=r"after 6 of 10 episodes .*--out"):
        run(fake_config(), tmp_path / "resumed")
    meta = json.loads((tmp_path / "resumed" / "metadata.json").read_text())
    assert meta["status"] == "interrupted" and meta["episodes_done"] == 6
    assert folder_status(tmp_path / "resumed") == "partial"
    with pytest.raises(GymlabError, match="not finished"):
        results.load(tmp_path / "resumed")
    fake.before_chunk = None
    run(fake_config(), tmp_path / "resumed")
    assert fake.batched[-1].calls == 2  # only the chunks after episode 6: 3 + 1 episodes
    assert_same_results(reference, tmp_path / "resumed")
    assert json.loads((tmp_path / "resumed" / "metadata.json").read_text())["sessions"] == 2
    assert not (tmp_path / "resumed" / "checkpoint").exists()


def test_a_complete_folder_is_not_trained_again(fake, tmp_path):
    out = run(fake_config(), tmp_path / "exp")
    before = snapshot(out)
    run(fake_config(), out)
    assert fake.batched[-1].calls == 4 and len(fake.batched) == 1  # no trainer built the second time
    assert snapshot(out) == before


def test_a_folder_with_another_config_is_refused_and_left_alone(fake, tmp_path):
    out = run(fake_config(), tmp_path / "exp")
    before = snapshot(out)
    with pytest.raises(GymlabError, match=r"holds a different experiment \(differs in agent.lr, runs\)"):
        run(fake_config(runs=2, lr=0.3), out)
    assert snapshot(out) == before


def test_a_foreign_folder_is_refused(fake, tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(GymlabError, match="not a gymlab results folder"):
        run(fake_config(), tmp_path)
    assert [p.name for p in tmp_path.iterdir()] == ["notes.txt"]


def test_a_damaged_checkpoint_is_a_one_line_error(fake, tmp_path):
    fake.before_chunk = lambda chunk: (_ for _ in ()).throw(KeyboardInterrupt) if chunk == 1 else None
    with pytest.raises(TrainingInterrupted):
        run(fake_config(), tmp_path / "exp")
    (tmp_path / "exp" / "checkpoint" / "state.safetensors").write_bytes(b"\x00garbage")
    fake.before_chunk = None
    with pytest.raises(GymlabError, match="cannot read the checkpoint .*remove it to start over"):
        run(fake_config(), tmp_path / "exp")


def test_load_api_and_damaged_files(fake, tmp_path):
    out = run(fake_config(), tmp_path / "exp")
    res = results.load(out)
    assert res.config == fake_config().to_dict() and res.metadata["status"] == "complete"
    assert list(res.records.columns) == COLUMNS and res.summary["runs"] == 3
    params = results.load_params(out, 1)
    assert set(params) == {"w"} and params["w"].shape == (4,)
    with pytest.raises(GymlabError, match="no parameters for run 5"):
        results.load_params(out, 5)
    (out / "params" / "run_001.safetensors").write_bytes(b"not a safetensors file")
    with pytest.raises(GymlabError, match="cannot read .*run_001.safetensors"):
        results.load_params(out, 1)
    (out / "records.parquet").write_bytes(b"PAR1 broken")
    with pytest.raises(GymlabError, match="cannot read .*records.parquet") as info:
        results.load(out)
    assert "\n" not in str(info.value)
    with pytest.raises(GymlabError, match="no results folder"):
        results.load(tmp_path / "missing")


@pytest.mark.slow
def test_a_blocked_local_backend_trains_experiments_of_one_compile_group_with_one_program(tmp_path):
    # successive halving's backend (sweeps/halving.py): rungs of 6 and 2 runs through one 2-run program
    from gymlab.backends import local

    sets = [("runs", "6"), ("episodes", "4"), ("chunk_episodes", "2"), ("hidden", "[8]"), ("batch_size", "8"),
            ("memory_size", "64")]
    six = resolve_config("dqn", "CartPole-v0", overrides=sets)
    two = resolve_config("dqn", "CartPole-v0", overrides=sets + [("runs", "2"), ("lr", "3e-4")])
    backend = local.LocalBackend(block_runs=2)
    for cfg, name in ((six, "six"), (two, "two")):
        run_experiment(cfg, tmp_path / name, progress=False, quiet=True, backend=backend)
    (batch,) = backend._batches.values()  # lr is traced: one compile group
    assert [f._cache_size() for f in batch._runs.values()] == [1]
    run_experiment(two, tmp_path / "alone", progress=False, quiet=True)  # the plain local backend
    assert_same_results(tmp_path / "alone", tmp_path / "two")
    run_experiment(six, tmp_path / "six-alone", progress=False, quiet=True)
    assert_same_results(tmp_path / "six-alone", tmp_path / "six")
