"""Every byte gymlab reads back is checked: a file damaged inside (well-formed, its header intact) is
refused in one line naming it, exit 2, with nothing in the folder changed; so is a resume whose
config.yaml was edited after training began. Files without a checksum (an older gymlab's) still read."""

from __future__ import annotations

import dataclasses
import shutil

import numpy as np
import pytest
import yaml
from exp_helpers import assert_same_results

from gymlab.backends import units
from gymlab.configs import algorithms
from gymlab.configs.experiment import parse_set, resolve_config
from gymlab.errors import ExperimentError
from gymlab.experiments.runner import run_experiment
from gymlab.store import checksums, files, results
from gymlab.store.storage import Storage

SETS = ["chunk_episodes=10", "hidden=[8]", "batch_size=8", "memory_size=64"]


def config(episodes: int):
    """What `gymlab train dqn CartPole-v0 --runs 2 --episodes N --set ...SETS` resolves."""
    overrides = parse_set(SETS) + [("runs", "2"), ("episodes", str(episodes))]
    return resolve_config("dqn", "CartPole-v0", overrides=overrides)


def train_args(out, episodes: int = 20, *extra: str) -> list:
    return ["train", "dqn", "CartPole-v0", "--runs", 2, "--episodes", episodes,
            *[a for s in SETS for a in ("--set", s)], *extra, "--out", out, "--quiet"]


class Killed(Exception):
    """Stands for a kill after the last checkpoint, before the final files."""


def killed(*_):
    raise Killed


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """(a complete folder of 20 episodes, the same experiment killed before its final files)."""
    root = tmp_path_factory.mktemp("integrity")
    complete = run_experiment(config(20), root / "complete", progress=False, quiet=True)
    with pytest.raises(Killed):
        run_experiment(config(20), root / "interrupted", progress=False, quiet=True, finish=killed)
    return complete, root / "interrupted"


@pytest.fixture
def complete(trained, tmp_path):
    return shutil.copytree(trained[0], tmp_path / "complete")


@pytest.fixture
def interrupted(trained, tmp_path):
    return shutil.copytree(trained[1], tmp_path / "interrupted")


def state(folder):
    """Every file's bytes and mtime under `folder` (the lock file aside: it holds the last writer's pid)."""
    return {str(p.relative_to(folder)): (p.read_bytes(), p.stat().st_mtime_ns)
            for p in sorted(folder.rglob("*")) if p.is_file() and p.name != ".gymlab.lock"}


def damage_middle(path):
    """Flip 16 bytes in the second half of a safetensors file's data; the file stays well-formed."""
    data = bytearray(path.read_bytes())
    start = 8 + int.from_bytes(data[:8], "little")
    at = start + (len(data) - start) * 3 // 4
    data[at:at + 16] = bytes(b ^ 0x55 for b in data[at:at + 16])
    path.write_bytes(bytes(data))


def damage_records(path):
    """Change one episode's length in the middle of records.parquet, rewritten well-formed with its old
    schema metadata (so with its old checksum)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    lengths = table.column("length").to_numpy().copy()
    lengths[len(lengths) // 2] += 1
    table = table.set_column(table.column_names.index("length"), "length", pa.array(lengths))
    pq.write_table(table.replace_schema_metadata(pq.read_schema(path).metadata), path)


def assert_refused(cli, args, folder, names):
    """`gymlab args` exits 2 with one line naming `names` and saying it is damaged; `folder` is unchanged."""
    before = state(folder)
    code, out, err = cli(args)
    assert code == 2, (out, err)
    assert err.startswith("error: ") and err.count("\n") == 1 and names in err and "damaged" in err, err
    assert "already complete" not in out + err
    assert state(folder) == before


def test_undamaged_folders_resume_and_rerun_as_before(cli, complete, interrupted):
    code, out, err = cli(train_args(interrupted))
    assert code == 0, err
    assert_same_results(complete, interrupted)  # the resume reads its checked checkpoint: the same bits
    before = state(complete)
    code, out, _ = cli(train_args(complete, 20, "--json"))
    assert code == 0 and '"already_complete": true' in out and state(complete) == before


def test_a_continuation_damaged_inside_is_refused_and_nothing_changes(cli, complete):
    damage_middle(complete / "continuation.safetensors")
    assert_refused(cli, train_args(complete, 30), complete, "continuation.safetensors")


@pytest.mark.parametrize("damaged", ["records.parquet", "params/run_001.safetensors", "continuation.safetensors"])
def test_rerunning_a_complete_folder_with_a_damaged_file_says_so(cli, complete, damaged):
    (damage_records if damaged == "records.parquet" else damage_middle)(complete / damaged)
    assert_refused(cli, train_args(complete), complete, damaged)
    if damaged != "continuation.safetensors":
        with pytest.raises(ExperimentError, match="damaged") as info:
            results.load(complete) if damaged == "records.parquet" else results.load_params(complete, 1)
        assert damaged in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize("episodes", [20, 30], ids=["resume", "resume-to-a-larger-budget"])
def test_a_checkpoint_damaged_inside_is_refused_and_nothing_changes(cli, interrupted, episodes):
    damage_middle(interrupted / "checkpoint" / "state.safetensors")
    assert_refused(cli, train_args(interrupted, episodes), interrupted, "checkpoint/state.safetensors")


def test_a_resume_after_config_yaml_was_edited_is_refused(cli, interrupted):
    path = interrupted / "config.yaml"
    edited = yaml.safe_load(path.read_text())
    assert edited["agent"]["lr"] == 1e-4
    edited["agent"]["lr"] = 0.05
    path.write_text(yaml.safe_dump(edited, sort_keys=False))
    args = train_args(interrupted, 20, "--set", "lr=0.05")
    before = state(interrupted)
    code, _, err = cli(args)
    assert code == 2 and err.count("\n") == 1 and "agent.lr" in err and "state.safetensors" in err, err
    assert state(interrupted) == before
    # a checkpoint without the config (an older gymlab's) is still held to its traced values, hp/lr
    checkpoint = interrupted / "checkpoint" / "state.safetensors"
    arrays, meta = files.read_arrays(checkpoint)
    files.write_arrays(checkpoint, arrays, {k: v for k, v in meta.items() if k != "config"})
    before = state(interrupted)
    code, _, err = cli(args)
    assert code == 2 and err.count("\n") == 1 and "lr = 0.0001 for run 0, the config 0.05" in err, err
    assert state(interrupted) == before


def test_a_unit_file_damaged_inside_or_of_other_traced_values_is_refused(tmp_path):
    cfg = config(10)
    keys = np.asarray(algorithms.run_keys(cfg.seed, cfg.runs))
    hp = units.run_hp(cfg, units.make_trainer(cfg))
    job = units.UnitJob(cfg, range(2), keys, hp, Storage(str(tmp_path / "st")), "k/runs-0-2.safetensors")
    assert units.UnitProgram().step(job)["done"] == 10
    file = tmp_path / "st" / "k" / "runs-0-2.safetensors"
    other = dataclasses.replace(job, hp={k: v * 2 for k, v in job.hp.items()})
    with pytest.raises(ExperimentError, match="the config was changed after training began"):
        units.UnitProgram().step(other)
    damage_middle(file)
    before = file.read_bytes()
    for read in (lambda: job.storage.read(job.name), lambda: units.UnitProgram().step(job)):
        with pytest.raises(ExperimentError, match="damaged.*remove it to start that unit over") as info:
            read()
        assert "runs-0-2.safetensors" in str(info.value) and "\n" not in str(info.value)
    assert file.read_bytes() == before


def test_a_streamed_file_holds_the_checksum_of_its_arrays_and_files_without_one_still_read(tmp_path):
    from safetensors import safe_open
    from safetensors.numpy import save_file

    rng = np.random.default_rng(0)
    parts = [{"a/w": rng.normal(size=(n, 3)).astype(np.float32), "done": rng.random(n) < 0.5} for n in (2, 5)]
    files.write_array_parts(tmp_path / "p.safetensors", [({k: (v.dtype, v.shape) for k, v in p.items()},
                                                          lambda p=p: p) for p in parts])
    whole = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    with safe_open(str(tmp_path / "p.safetensors"), framework="numpy") as f:
        assert f.metadata() == {checksums.KEY: checksums.digest(whole)}
    save_file(whole, str(tmp_path / "old.safetensors"), metadata={"run": "0"})  # as an older gymlab wrote
    got, meta = files.read_arrays(tmp_path / "old.safetensors")
    assert meta == {"run": "0"} and all(np.array_equal(got[k], whole[k]) for k in whole)


def test_a_value_float32_holds_as_0_or_a_denormal_is_refused_like_an_overflow(cli, tmp_path):
    for value in ("1e-60", "1e-40"):
        code, _, err = cli(["train", "dqn", "CartPole-v0", "--set", f"tau={value}", "--out", tmp_path / "x", "-q"])
        assert code == 2 and err.count("\n") == 1 and f"tau={float(value)!r}" in err and "float32" in err, err
    assert not (tmp_path / "x").exists()
