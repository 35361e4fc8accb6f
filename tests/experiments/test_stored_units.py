"""Work units that checkpoint themselves, without Ray: shared storage, a unit's chunk step and its resume
from its own file, final carries read part by part, and the streamed continuation file."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from gymlab.backends import units
from gymlab.configs import algorithms
from gymlab.configs.experiment import resolve_config
from gymlab.errors import ExperimentError
from gymlab.store import files
from gymlab.store.run_source import Part, RunSource
from gymlab.store.storage import Storage

RNG = np.random.default_rng(0)


def arrays(rows: int) -> dict[str, np.ndarray]:
    return {"q/w": RNG.normal(size=(rows, 3, 2)).astype(np.float32), "key": RNG.integers(0, 9, (rows, 2), np.uint32),
            "done": RNG.random(rows) < 0.5, "t": np.arange(rows, dtype=np.int64)}


def specs(a: dict[str, np.ndarray]) -> dict:
    return {k: (v.dtype, v.shape) for k, v in a.items()}


def test_array_parts_read_back_as_the_concatenation(tmp_path):
    a, b, c = arrays(3), arrays(1), arrays(4)
    files.write_array_parts(tmp_path / "p.safetensors", [(specs(x), lambda x=x: x) for x in (a, b, c)], {"m": "7"})
    got, meta = files.read_arrays(tmp_path / "p.safetensors")
    assert meta == {"m": "7"} and sorted(got) == sorted(a)
    for k in a:
        want = np.concatenate([a[k], b[k], c[k]])
        assert got[k].dtype == want.dtype and np.array_equal(got[k], want)


def test_array_parts_that_hold_different_arrays_are_refused(tmp_path):
    a, b = arrays(2), arrays(2)
    del b["t"]
    with pytest.raises(ValueError, match="different arrays"):
        files.write_array_parts(tmp_path / "p.safetensors", [(specs(a), lambda: a), (specs(b), lambda: b)])
    assert not (tmp_path / "p.safetensors").exists()


@pytest.mark.parametrize("as_uri", [False, True])
def test_storage_writes_reads_and_removes_files_and_survives_pickling(tmp_path, as_uri):
    uri = f"file://{tmp_path / 'st'}" if as_uri else str(tmp_path / "st")
    store = Storage(uri)
    a = arrays(2)
    store.write("k/u.safetensors", a, {"episodes_done": "4"})
    again = pickle.loads(pickle.dumps(store))  # what an actor receives
    got, meta = again.read("k/u.safetensors")
    assert meta == {"episodes_done": "4"} and all(np.array_equal(got[k], a[k]) for k in a)
    assert not [p for p in (tmp_path / "st" / "k").iterdir() if p.name != "u.safetensors"]  # no temporary left
    assert store.read("k/none.safetensors") is None
    store.remove_dir("k")
    assert store.read("k/u.safetensors") is None and not (tmp_path / "st" / "k").exists()


def test_a_damaged_unit_file_or_a_bad_uri_is_one_line(tmp_path):
    store = Storage(str(tmp_path))
    (tmp_path / "u.safetensors").write_bytes(b"\x10\x00\x00\x00\x00\x00\x00\x00{not json")
    with pytest.raises(ExperimentError, match=r"cannot read .*u\.safetensors .*remove it") as info:
        store.read("u.safetensors")
    assert "\n" not in str(info.value)
    with pytest.raises(ExperimentError, match="--storage 'nosuch://x' cannot be opened"):
        Storage("nosuch://x")


def test_a_relative_storage_path_names_the_same_folder_from_anywhere(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert Storage("units").uri == str(tmp_path / "units")


@pytest.mark.parametrize("text", ['{"uri": "x"}', '{"uri": "x", "key": "k", "units": [[0]]}', "[1, 2]", "{not json"])
def test_a_damaged_storage_plan_is_one_line(tmp_path, text):
    from gymlab.backends.stored import read_plan

    (tmp_path / "storage.json").write_text(text)
    with pytest.raises(ExperimentError) as info:
        read_plan(tmp_path / "storage.json")
    assert "storage.json" in str(info.value) and "\n" not in str(info.value)
    assert read_plan(tmp_path / "none.json") is None


def test_a_run_source_in_parts_gives_what_the_same_carries_held_give():
    end, boundary = arrays(6), arrays(6)
    held = RunSource.held(end, (boundary, 4), done=6)
    cut = [range(0, 1), range(1, 4), range(4, 6)]
    parted = RunSource([Part(r, specs(end) | {k: (v.dtype, (len(r), *v.shape[1:])) for k, v in end.items()},
                             lambda r=r: ({k: v[r.start:r.stop] for k, v in end.items()},
                                          {k: v[r.start:r.stop] for k, v in boundary.items()})) for r in cut], 4)
    for source in (held, parted):
        assert source.runs == 6 and source.continuation_done == 4
        taken = source.take(range(0, 5))  # across parts
        assert np.array_equal(taken["q"]["w"], end["q/w"][:5]) and np.array_equal(taken["key"], end["key"][:5])
        sub = source.sub(range(3, 6))
        assert sub.runs == 3 and np.array_equal(sub.take(range(1, 2))["t"], end["t"][4:5])
        joined = [load() for _, load in sub.continuation_parts()]
        assert np.array_equal(np.concatenate([j["t"] for j in joined]), boundary["t"][3:6])


def unit_job(tmp_path, cfg):
    keys = np.asarray(algorithms.run_keys(cfg.seed, cfg.runs))
    trainer = units.make_trainer(cfg)
    return units.UnitJob(cfg, range(cfg.runs), keys, units.run_hp(cfg, trainer), Storage(str(tmp_path / "st")),
                         "k/runs-0-2.safetensors")


def test_a_unit_resumed_from_its_file_by_another_process_gives_the_same_bits(tmp_path):
    cfg = resolve_config("dqn", "CartPole-v0", overrides=[("runs", "2"), ("episodes", "7"), ("chunk_episodes", "3"),
                                                          ("batch_size", "16"), ("memory_size", "128"),
                                                          ("hidden", "16,16")])
    job = unit_job(tmp_path, cfg)
    whole = units.UnitProgram()
    replies = [whole.step(job) for _ in range(3)]
    assert [r["done"] for r in replies] == [3, 6, 7] and replies[0]["resumed_from"] is None
    final, final_meta = job.storage.read(job.name)
    assert final_meta == {"episodes_done": "7", "boundary_done": "6"}
    assert whole.step(job)["done"] == 7  # a complete unit is not advanced again
    job.storage.remove_dir("k")
    first = units.UnitProgram()
    first.step(job)
    first.step(job)  # its file now holds episode 6; a fresh process (a restarted worker) takes it from there
    again = units.UnitProgram()
    reply = again.step(job)
    assert reply["resumed_from"] == 6 and reply["done"] == 7
    resumed, _ = job.storage.read(job.name)
    assert sorted(resumed) == sorted(final)
    for k in final:
        assert resumed[k].tobytes() == final[k].tobytes(), k
    # and what the unit holds is what the local batch computes chunk by chunk
    batch = algorithms.batched(units.make_trainer(cfg))
    carries = units.with_hp(batch.init(job.keys), job.hp) if job.hp else batch.init(job.keys)
    recs = []
    for n in (3, 3, 1):
        carries, r = batch.run_episodes(carries, n)
        recs.append(np.asarray(r["length"]))
    assert np.array_equal(final["records/length"], np.concatenate(recs, axis=1))
