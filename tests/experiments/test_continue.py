"""Continuing a finished experiment to more episodes equals training the larger budget from the start,
bit for bit; the chunk sequence is the fresh run's; any other difference is still refused."""

from __future__ import annotations

import json
import shutil

import pytest
from exp_helpers import assert_same_results, snapshot

from gymlab.configs.experiment import resolve_config
from gymlab.errors import GymlabError, TrainingInterrupted
from gymlab.experiments.runner import folder_status, run_experiment
from gymlab.store import results


def config(algo="fake", episodes=10, chunk=3, runs=3, **agent):
    pairs = [("runs", str(runs)), ("episodes", str(episodes)), ("chunk_episodes", str(chunk))]
    return resolve_config(algo, "CartPole-v0", overrides=pairs + [(k, str(v)) for k, v in agent.items()])


def run(cfg, out, **kwargs):
    return run_experiment(cfg, out, progress=False, quiet=True, **kwargs)


@pytest.mark.slow
@pytest.mark.parametrize("first, then", [(9, 15), (10, 17), (10, 11), (2, 7)],
                         ids=["boundary-to-boundary", "short-chunk-to-short", "short-chunk-in-chunk", "one-chunk"])
def test_continuing_equals_the_larger_budget_from_the_start(fake, tmp_path, first, then):
    fresh = run(config(episodes=then), tmp_path / "fresh")
    fresh_sizes = fake.batched[-1].sizes
    out = run(config(episodes=first), tmp_path / "continued")
    assert (out / "continuation.safetensors").is_file() and not (out / "checkpoint").exists()
    run(config(episodes=then), out)
    boundary = first - first % 3
    assert fake.batched[-1].sizes == fresh_sizes[boundary // 3:]  # the fresh run's chunks from the boundary on
    assert_same_results(fresh, out)
    meta = json.loads((out / "metadata.json").read_text())
    assert meta["status"] == "complete" and meta["episodes_done"] == then and meta["sessions"] == 2
    assert results.load(out).config == config(episodes=then).to_dict() and results.load(out).summary["episodes"] == then
    assert not (out / "checkpoint").exists()


def test_continuing_twice_and_interrupted_continuations_resume(fake, tmp_path):
    fresh = run(config(episodes=20), tmp_path / "fresh")
    out = run(config(episodes=7), tmp_path / "exp")
    fake.before_chunk = lambda chunk: (_ for _ in ()).throw(KeyboardInterrupt) if chunk == 1 else None
    with pytest.raises(TrainingInterrupted):
        run(config(episodes=13), out)
    assert folder_status(out) == "partial" and results.load_records(out).shape[0] == 21  # old files stay
    with pytest.raises(GymlabError, match="not finished"):
        results.load(out)  # a continuation under way is not a finished experiment
    fake.before_chunk = None
    run(config(episodes=13), out)
    run(config(episodes=20), out)
    assert_same_results(fresh, out)
    assert json.loads((out / "metadata.json").read_text())["sessions"] == 4


def test_a_partial_folder_takes_a_larger_budget(fake, tmp_path):
    fresh = run(config(episodes=14), tmp_path / "fresh")
    fake.before_chunk = lambda chunk: (_ for _ in ()).throw(KeyboardInterrupt) if chunk == 2 else None
    with pytest.raises(TrainingInterrupted):
        run(config(episodes=10), tmp_path / "exp")
    fake.before_chunk = None
    run(config(episodes=14), tmp_path / "exp")
    assert_same_results(fresh, tmp_path / "exp")


def test_fewer_episodes_or_any_other_difference_is_refused_untouched(fake, tmp_path):
    out = run(config(episodes=10), tmp_path / "exp")
    before = snapshot(out)
    with pytest.raises(GymlabError, match="holds 10 episodes per run; .*more episodes, not fewer"):
        run(config(episodes=6), out)
    with pytest.raises(GymlabError, match=r"different experiment \(differs in agent.lr, episodes\)"):
        run(config(episodes=20, lr=0.3), out)
    with pytest.raises(GymlabError, match=r"differs in chunk_episodes, episodes"):
        run(config(episodes=20, chunk=5), out)
    assert snapshot(out) == before


def test_a_folder_without_continuation_state_is_a_one_line_error(fake, tmp_path):
    out = run(config(episodes=6), tmp_path / "exp")
    (out / "continuation.safetensors").unlink()
    before = snapshot(out)
    with pytest.raises(GymlabError, match="without continuation.safetensors .*cannot be continued") as info:
        run(config(episodes=9), out)
    assert "\n" not in str(info.value) and snapshot(out) == before


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["reinforce", "dqn"])
def test_real_algorithms_continue_bit_identically(tmp_path, algo):
    """5 episodes (a short last chunk of 1) continued to 8 equal 8 from the start, records and params."""
    fresh = run(config(algo, episodes=8, chunk=2, runs=2), tmp_path / "fresh")
    out = run(config(algo, episodes=5, chunk=2, runs=2), tmp_path / "continued")
    run(config(algo, episodes=8, chunk=2, runs=2), out)
    assert_same_results(fresh, out)


def test_the_same_command_with_more_episodes_continues(cli, fake, tmp_path):
    args = ["train", "fake", "CartPole-v0", "--runs", "2", "--set", "chunk_episodes=3", "--quiet"]
    assert cli([*args, "--episodes", "7", "--out", tmp_path / "fresh"])[0] == 0
    assert cli([*args, "--episodes", "4", "--out", tmp_path / "exp"])[0] == 0
    code, _, err = cli([*args, "--episodes", "7", "--out", tmp_path / "exp"])
    assert code == 0, err
    assert_same_results(tmp_path / "fresh", tmp_path / "exp")
    code, _, err = cli([*args, "--episodes", "5", "--out", tmp_path / "exp"])
    assert code == 2 and err.startswith("error: ") and "not fewer" in err and err.count("\n") == 1


@pytest.mark.slow
def test_a_folder_written_before_a_traced_field_existed_continues_with_its_default(tmp_path):
    """A REINFORCE folder from before `entropy_coef` (its continuation has no hp/entropy_coef) continues as
    one written now; a continuation lacking any other array is refused in one line."""
    from gymlab.store import files

    fresh = run(config("reinforce", episodes=8, chunk=2, runs=2), tmp_path / "fresh")
    out = run(config("reinforce", episodes=5, chunk=2, runs=2), tmp_path / "old")
    file = out / "continuation.safetensors"
    arrays, meta = files.read_arrays(file)
    assert (arrays.pop("hp/entropy_coef") == 0).all()
    files.write_arrays(file, arrays, metadata=meta)
    damaged = shutil.copytree(out, tmp_path / "damaged")
    files.write_arrays(damaged / file.name, {k: v for k, v in arrays.items() if k != "hp/gamma"}, metadata=meta)
    run(config("reinforce", episodes=8, chunk=2, runs=2), out)
    assert_same_results(fresh, out)
    with pytest.raises(GymlabError, match="hp/gamma") as info:
        run(config("reinforce", episodes=8, chunk=2, runs=2), damaged)
    assert "\n" not in str(info.value)
