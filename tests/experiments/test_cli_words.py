"""Bad input in gymlab's words, one line and exit 2: did-you-mean for names, an option without its value,
a file where an output folder goes, a number out of an option's range."""

from __future__ import annotations

import pytest
from test_cli import assert_one_line_error


@pytest.mark.parametrize(("args", "fragment"), [
    (["train", "dqm", "CartPole-v0"], "unknown algorithm 'dqm'; did you mean 'dqn'?"),
    (["sweep", "reinfroce", "CartPole-v0", "--grid", "lr=1e-3,1e-2"], "did you mean 'reinforce'?"),
    (["train", "dqn", "cartpole-v0"], "unknown environment 'cartpole-v0'; did you mean 'CartPole-v0'?"),
    (["train", "dqn", "CartPole-v0", "--preset", "tunned"], "no preset 'tunned' for dqn on CartPole-v0; did you "
                                                            "mean 'tuned'?"),
    (["train", "ppo", "CartPole-v0", "--preset", "zzz"], "no preset 'zzz' for ppo on CartPole-v0; known: cleanrl"),
    (["train", "sac", "CartPole-v0"], "unknown algorithm 'sac'; known: dqn, reinforce, ppo"),
    (["train", "dqn", "CartPole-v0", "--set", "--runs", "2"], "--set lacks a value (the next word is the option "
                                                              "--runs)"),
    (["sweep", "dqn", "CartPole-v0", "--grid", "--set", "lr=1"], "--grid lacks a value"),
    (["evaluate", "no/such/folder", "--episodes", "0"], "--episodes must be >= 1, got 0"),
    (["evaluate", "no/such/folder", "--episodes=0"], "--episodes must be >= 1, got 0"),
    (["evaluate", "no/such/folder", "--seed", "-1"], "--seed must be >= 0, got -1"),
    (["evaluate", "no/such/folder", "--episodes", "many"], "--episodes expects a whole number, got 'many'"),
    (["reproduce", "--episodes", "0"], "--episodes must be >= 1, got 0"),
])
def test_bad_input_in_gymlabs_words(cli, tmp_path, monkeypatch, args, fragment):
    monkeypatch.chdir(tmp_path)
    code, out, err = cli(args)
    assert_one_line_error(code, out, err, fragment)
    assert "Input should" not in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("command", [["plot", "some/folder"], ["report", "some/folder"], ["reproduce"],
                                     ["train", "dqn", "CartPole-v0"]])
def test_a_file_as_out_is_refused_in_one_line(cli, tmp_path, command):
    file = tmp_path / "taken.txt"
    file.write_text("mine")
    code, out, err = cli([*command, "--out", file])
    assert_one_line_error(code, out, err, f"{file} exists and is not a")
    assert "refusing to write into it" in err and file.read_text() == "mine" and list(tmp_path.iterdir()) == [file]
    code, out, err = cli([*command, "--out", file / "sub"])  # a file on the way there
    assert_one_line_error(code, out, err)
    assert file.read_text() == "mine"
