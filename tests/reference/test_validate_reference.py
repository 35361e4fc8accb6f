"""`validate --reference pytorch` at a tiny scale: the folders and validation.json it writes, the reuse of
finished reference runs, the reference's determinism, and bad input (one error line, exit 2)."""

from __future__ import annotations

import json

import pandas as pd
import pytest
from typer.testing import CliRunner

from gymlab.cli import app
from gymlab.faithfulness import reference_runs, validate
from gymlab.store import results


@pytest.mark.slow
def test_validate_writes_a_results_folder_and_the_verdict(tmp_path):
    report = validate.validate("dqn", "CartPole-v0", runs=2, episodes=3, chunk_episodes=3, out=tmp_path,
                               reference="pytorch", reference_runs=3, workers=2)
    saved = json.loads((tmp_path / "validation.json").read_text())
    assert saved == json.loads(json.dumps(report))
    assert saved["other"] == "pytorch" and set(saved["sides"]) == {"compiled", "pytorch"}
    assert saved["sides"]["pytorch"]["runs"] == 3 and saved["sides"]["compiled"]["runs"] == 2
    for key in ("converged_p_two_sided", "mean_length_all_p_two_sided", "mean_length_all_diff_mean_ci"):
        assert key in saved["tests"]
    assert saved["speed_ratio_host_over_compiled"] > 0 and "--reference pytorch" in saved["command"]
    ref = results.load(tmp_path / "pytorch")  # an ordinary results folder: plot and report read it
    assert ref.config["env"] == "gymnasium:CartPole-v0" and ref.config["reference"] == "pytorch"
    assert sorted(ref.records["run"].unique()) == [0, 1, 2] and (ref.records["episode"].max() == 2)
    assert (ref.records.groupby("run")["cum_steps"].max() == ref.records.groupby("run")["length"].sum()).all()
    assert results.load_params(tmp_path / "pytorch", 2)["q"]["layer_0"]["w"].shape == (4, 64)
    assert ref.metadata["status"] == "complete" and len(ref.metadata["reference"]["run_seconds"]) == 3


@pytest.mark.slow
def test_finished_reference_runs_are_reused_and_a_rerun_is_the_same(tmp_path):
    _, cfg = validate.side_configs("reinforce", "CartPole-v0", "study", 2, 4, 0, 4, "pytorch", 2)
    out = reference_runs.run_reference(cfg, tmp_path / "ref", workers=1)
    first = pd.read_parquet(out / "records.parquet")
    saved_run = reference_runs.run_file(out, 1).read_bytes()
    (out / "metadata.json").unlink()  # unfinished again, with both runs saved
    reference_runs.run_file(out, 0).unlink()  # run 0 must be trained again, run 1 reused
    reference_runs.run_reference(cfg, out, workers=1)
    assert reference_runs.run_file(out, 1).read_bytes() == saved_run
    again = pd.read_parquet(out / "records.parquet")
    pd.testing.assert_frame_equal(first.drop(columns=["loss", "value_mean"]),
                                  again.drop(columns=["loss", "value_mean"]))
    assert len(first) == 8 and first["length"].between(1, 200).all()


def test_bad_input_is_one_error_line_and_writes_nothing(tmp_path):
    runner = CliRunner()
    cases = [
        ["validate", "dqn", "--env", "CartPole-v0", "--reference", "tensorflow"],
        ["validate", "dqn", "--env", "CartPole-v0", "--reference", "pytorch", "--preset", "tuned"],  # lr decay
    ]
    for i, args in enumerate(cases):
        out = tmp_path / f"case{i}"
        result = runner.invoke(app, [*args, "--runs", "2", "--episodes", "2", "--out", str(out), "-q"])
        assert result.exit_code == 2, result.output
        lines = [line for line in result.output.splitlines() if line.strip()]
        assert len(lines) == 1 and lines[0].startswith("error: "), result.output
        assert not out.exists()
    assert "unknown reference 'tensorflow'" in runner.invoke(app, [*cases[0], "--out", str(tmp_path / "x")]).output
