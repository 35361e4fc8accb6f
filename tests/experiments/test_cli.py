"""`gymlab train` / `presets` from the command line: one-line errors, nothing written or lost, --json."""

from __future__ import annotations

import json

import pytest
import yaml
from exp_helpers import snapshot

FAKE = ["train", "fake", "CartPole-v0", "--runs", "2", "--episodes", "4", "--set", "chunk_episodes=2"]


def assert_one_line_error(code, out, err, *fragments):
    assert code == 2, (code, err)
    assert err.startswith("error: ") and err.count("\n") == 1 and "Traceback" not in err, err
    for fragment in fragments:
        assert fragment in err, err


@pytest.mark.parametrize(("args", "fragment"), [
    (["train", "sac", "CartPole-v0"], "unknown algorithm 'sac'"),
    (["train", "dqn", "Pong-v5"], "unknown environment 'Pong-v5'"),
    (["train", "dqn", "CartPole-v0", "--preset", "nope"], "no preset 'nope'"),
    (["train", "dqn", "CartPole-v0", "--set", "eps_ends=0.1"], "did you mean 'eps_end'"),
    (["train", "dqn", "CartPole-v0", "--set", "lr=-0.001"], "lr must be > 0"),
    (["train", "dqn", "CartPole-v0", "--set", "eps_start=1.5"], "eps_start must be in [0, 1]"),
    (["train", "dqn", "CartPole-v0", "--runs", "0"], "runs must be >= 1"),
    (["train", "dqn", "CartPole-v0", "--episodes", "-5"], "episodes must be >= 1"),
    (["train", "dqn", "CartPole-v0", "--set", "lr=fast"], "expects a number, got 'fast'"),
    (["train", "dqn", "CartPole-v0", "--runs", "two"], "runs expects a whole number"),
    (["train", "dqn", "CartPole-v0", "--config", "missing.yaml"], "config file not found"),
    (["train", "dqn"], "Missing argument"),
    (["train", "dqn", "CartPole-v0", "--bogus"], "No such option"),
    (["evaluate", "no/such/folder"], "no results folder"),
])
def test_bad_input_is_one_line_exit_2_and_writes_nothing(cli, tmp_path, monkeypatch, args, fragment):
    monkeypatch.chdir(tmp_path)
    assert_one_line_error(*cli([*args, "--out", tmp_path / "out"] if args[0] == "train" and len(args) > 2
                               else args), fragment)
    assert list(tmp_path.iterdir()) == []


def test_malformed_yaml(cli, tmp_path):
    (tmp_path / "c.yaml").write_text("agent:\n  lr: [0.1\n")
    assert_one_line_error(*cli(["train", "dqn", "CartPole-v0", "--config", tmp_path / "c.yaml",
                                "--out", tmp_path / "out"]), "malformed YAML", "line")
    assert not (tmp_path / "out").exists()


def test_print_config_prints_the_resolved_yaml(cli, tmp_path):
    code, out, _ = cli(["train", "dqn", "CartPole-v0", "--set", "lr=5e-4", "--runs", "3", "--print-config",
                        "--out", tmp_path / "out"])
    cfg = yaml.safe_load(out)
    assert code == 0 and cfg["agent"]["lr"] == 5e-4 and cfg["runs"] == 3 and cfg["preset"] == "study"
    assert not (tmp_path / "out").exists()


def test_train_json_complete_and_refusal(cli, fake, tmp_path):
    out = tmp_path / "exp"
    code, stdout, err = cli([*FAKE, "--out", out, "--json"])
    assert code == 0, err
    report = json.loads(stdout)
    assert report["summary"]["runs"] == 2 and report["metadata"]["status"] == "complete"
    assert report["already_complete"] is False
    before = snapshot(out)
    code, stdout, err = cli([*FAKE, "--out", out, "--json"])
    assert code == 0 and json.loads(stdout)["already_complete"] is True
    code, stdout, err = cli([*FAKE, "--out", out])
    assert code == 0 and "already complete" in err
    assert_one_line_error(*cli([*FAKE, "--set", "lr=0.2", "--out", out]), "holds a different experiment",
                          "agent.lr")
    assert snapshot(out) == before


def test_quiet_prints_nothing(cli, fake, tmp_path):
    code, stdout, err = cli([*FAKE, "--out", tmp_path / "exp", "--quiet"])
    assert (code, stdout, err) == (0, "", "")


def test_presets_lists_values_and_sources(cli):
    code, out, _ = cli(["presets", "--json"])
    rows = json.loads(out)
    assert code == 0 and {(r["algo"], r["env"]) for r in rows} >= {("dqn", "CartPole-v0"), ("reinforce", "Acrobot-v1")}
    for row in rows:
        assert row["values"].keys() == row["sources"].keys() and all(row["sources"].values())
    code, out, _ = cli(["presets", "--algo", "reinforce", "--env", "CartPole-v0", "--full"])
    assert code == 0 and "lr_policy" in out and "reinforce CartPole-v0" in out


def test_presets_is_a_short_table_and_full_sources_on_request(cli, monkeypatch):
    from gymlab.configs.presets import preset_names

    monkeypatch.setenv("COLUMNS", "120")  # the purpose column wraps to the terminal's width
    code, out, _ = cli(["presets"])
    lines = out.splitlines()
    assert code == 0 and lines[1].split() == ["algorithm", "env", "preset", "purpose"]
    assert len(lines) < 2 * len(preset_names()) + 3 and "lr_policy" not in out  # a line or two per preset
    assert any(line.split()[:3] == ["dqn", "CartPole-v0", "tuned"] for line in lines)
    code, one, _ = cli(["presets", "--algo", "dqn", "--env", "CartPole-v0", "--preset", "tuned"])
    assert code == 0 and one.startswith("dqn CartPole-v0: preset 'tuned', gymlab's searches' values")
    assert "lr_decay_updates" in one and "CartPole-v0: preset 'study'" not in one
    code, full, _ = cli(["presets", "--full"])
    assert code == 0 and full.count(": preset '") == len(preset_names())
    assert "000_57967d32df23fedf" not in full  # the study by its title and section
    rows = json.loads(cli(["presets", "--algo", "dqn", "--env", "CartPole-v0", "--preset", "study", "--json"])[1])
    assert rows[0]["sources"]["tau"] == 'Gupta, "Reinforcement Learning - Gym Environments" §4.3: tau = 0.005, from ' \
                                        "PyTorch DQN tutorial (the study's [5])"


@pytest.mark.parametrize(("args", "fragment"), [
    (["--algo", "dqm"], "no presets for algorithm 'dqm'; did you mean 'dqn'?"),
    (["--env", "Acrobot-v2"], "no presets for environment 'Acrobot-v2'; did you mean 'Acrobot-v1'?"),
    (["--algo", "dqn", "--env", "CartPole-v0", "--preset", "tunde"], "no preset 'tunde' for dqn on CartPole-v0; "
                                                                     "did you mean 'tuned'?"),
    (["--algo", "reinforce", "--env", "CartPole-v1"], "no presets for reinforce on CartPole-v1"),
])
def test_presets_of_unknown_names_say_what_is_known(cli, args, fragment):
    assert_one_line_error(*cli(["presets", *args]), fragment)


def test_every_command_has_help(cli):
    for command in ([], ["train"], ["evaluate"], ["render"], ["presets"]):
        code, out, _ = cli([*command, "--help"])
        assert code == 0 and "Usage" in out
