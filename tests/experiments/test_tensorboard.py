"""TensorBoard events, read back with TensorBoard's own reader, equal records.parquet exactly: written
by the runner after every chunk (also across a resume and a continuation) and by export_tensorboard."""

from __future__ import annotations

import pytest
from exp_helpers import assert_events_match_records

from gymlab.configs.experiment import resolve_config
from gymlab.errors import GymlabError, TrainingInterrupted
from gymlab.experiments.runner import run_experiment
from gymlab.experiments.tensorboard import export_tensorboard, run_dir
from gymlab.store import results


def config(episodes=10, **agent):
    pairs = [("runs", "3"), ("episodes", str(episodes)), ("chunk_episodes", "3")]
    return resolve_config("fake", "CartPole-v0", overrides=pairs + [(k, str(v)) for k, v in agent.items()])


def run(cfg, out, **kwargs):
    return run_experiment(cfg, out, progress=False, quiet=True, **kwargs)


def event_files(tb):
    return sorted(p.name for p in tb.rglob("*tfevents*"))


def test_training_writes_every_run_after_every_chunk(fake, tmp_path):
    tb = tmp_path / "tb"
    seen = []
    fake.before_chunk = lambda chunk: seen.append(len(event_files(tb)))
    out = run(config(), tmp_path / "exp", tensorboard=tb)
    assert seen[0] == 0 and seen[1] == 3  # one file per run, there after the first chunk
    assert_events_match_records(tb, results.load(out).records)


def interrupt_then_resume(fake, out, first_tb, second_tb):
    """A session interrupted before its third chunk (events to `first_tb`), then one that finishes."""
    fake.before_chunk = lambda chunk: (_ for _ in ()).throw(KeyboardInterrupt) if chunk == 2 else None
    with pytest.raises(TrainingInterrupted):
        run(config(), out, tensorboard=first_tb)
    fake.before_chunk = None
    run(config(), out, tensorboard=second_tb)


def test_resume_and_continuation_add_each_episode_once(fake, tmp_path):
    tb = tmp_path / "tb"
    interrupt_then_resume(fake, tmp_path / "exp", tb, tb)
    assert_events_match_records(tb, results.load(tmp_path / "exp").records)
    run(config(episodes=16), tmp_path / "exp", tensorboard=tb)  # recomputes episode 9, writes 10..15
    assert_events_match_records(tb, results.load(tmp_path / "exp").records)
    assert len(event_files(run_dir(tb, 0))) == 3  # one file per session


def test_events_lost_in_a_kill_are_written_on_resume(fake, tmp_path):
    """A session killed after saving a chunk but before its events: the next session writes them."""
    tb = tmp_path / "tb"
    interrupt_then_resume(fake, tmp_path / "exp", tmp_path / "elsewhere", tb)  # tb never saw episodes 0..5
    assert_events_match_records(tb, results.load(tmp_path / "exp").records)


def test_export_of_a_finished_folder_is_exact_and_idempotent(fake, tmp_path):
    out = run(config(), tmp_path / "exp")
    tb = export_tensorboard(out, tmp_path / "tb")
    files = event_files(tb)
    export_tensorboard(out, tb)
    run(config(), out, tensorboard=tb)  # complete: syncs the events, trains nothing
    assert event_files(tb) == files and len(files) == 3
    assert_events_match_records(tb, results.load(out).records)


def test_a_real_folder_exports_exactly(trained_dir, tmp_path):
    records = results.load(trained_dir).records
    assert records["loss"].notna().any()
    assert_events_match_records(export_tensorboard(trained_dir, tmp_path / "tb"), records)


def test_events_of_another_experiment_are_refused(fake, tmp_path):
    tb = tmp_path / "tb"
    run(config(), tmp_path / "a", tensorboard=tb)
    files = event_files(tb)
    with pytest.raises(GymlabError, match=r"holds TensorBoard events of another experiment \(differs in agent.lr\)"):
        run(config(lr=0.3), tmp_path / "b", tensorboard=tb)
    assert not (tmp_path / "b").exists() and event_files(tb) == files


def test_a_record_cut_off_by_a_kill_is_written_once_more(fake, tmp_path):
    """SIGKILL can cut an event file mid-record: the reader skips it and the next session rewrites it."""
    tb = tmp_path / "tb"
    out = run(config(), tmp_path / "exp", tensorboard=tb)
    for file in tb.rglob("*tfevents*"):
        file.write_bytes(file.read_bytes()[:-5])
    export_tensorboard(out, tb)
    assert_events_match_records(tb, results.load(out).records)


def test_without_the_tensorboard_extra_it_is_a_one_line_error(fake, tmp_path, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "tensorboard.summary.writer.event_file_writer", None)  # import fails
    with pytest.raises(GymlabError, match=r"needs the tensorboard extra: pip install 'gymlab\[tensorboard\]'"):
        run(config(), tmp_path / "exp", tensorboard=tmp_path / "tb")
    assert list(tmp_path.iterdir()) == []


def test_a_later_session_file_sorts_after_the_earlier_one(fake, tmp_path, monkeypatch):
    """TensorBoard reads a run's files in name order; names hold the second, pid and an unpadded
    counter, so without care a second session within the same second could sort first (counter 9, 10)."""
    from tensorboard.summary.writer import event_file_writer

    monkeypatch.setattr(event_file_writer, "_global_uid", event_file_writer.AtomicCounter(9))
    tb = tmp_path / "tb"
    interrupt_then_resume(fake, tmp_path / "exp", tb, tb)
    files = sorted(run_dir(tb, 0).glob("*tfevents*"))  # name order, as TensorBoard reads them
    assert len(files) == 2 and files[0].stat().st_mtime_ns <= files[1].stat().st_mtime_ns
    assert_events_match_records(tb, results.load(tmp_path / "exp").records)
