"""`gymlab train --tensorboard`, a continuation with it, and `gymlab export` write exactly the records."""

from __future__ import annotations

from exp_helpers import assert_events_match_records

from gymlab.store import results

FAKE = ["train", "fake", "CartPole-v0", "--runs", "2", "--set", "chunk_episodes=2", "--quiet"]


def test_train_tensorboard_then_continue_then_export(cli, fake, tmp_path):
    out, tb = tmp_path / "exp", tmp_path / "tb"
    assert cli([*FAKE, "--episodes", "4", "--out", out, "--tensorboard", tb])[0] == 0
    assert_events_match_records(tb, results.load(out).records)
    assert cli([*FAKE, "--episodes", "6", "--out", out, "--tensorboard", tb])[0] == 0  # continued
    records = results.load(out).records
    assert records["episode"].max() == 5
    assert_events_match_records(tb, records)
    code, stdout, _ = cli(["export", out, "--tensorboard", tmp_path / "exported"])
    assert code == 0 and stdout.strip() == str(tmp_path / "exported")
    assert_events_match_records(tmp_path / "exported", records)


def test_export_of_a_missing_folder_is_one_line_exit_2(cli, tmp_path):
    code, _, err = cli(["export", tmp_path / "nothing", "--tensorboard", tmp_path / "tb"])
    assert code == 2 and err.startswith("error: ") and err.count("\n") == 1
