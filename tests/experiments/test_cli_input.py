"""`--set` in YAML, the result table at the end of `train`, and bad input that used to slip through
(huge seed, non-finite floats, configs too big for memory): one `error:` line, exit 2, folder untouched."""

from __future__ import annotations

import json

import pytest
import yaml
from exp_helpers import snapshot
from test_cli import FAKE, assert_one_line_error

from gymlab.experiments import memory


def print_config(cli, *sets):
    code, out, err = cli(["train", "dqn", "CartPole-v0", *[a for s in sets for a in ("--set", s)], "--print-config"])
    assert code == 0, err
    return yaml.safe_load(out)


def test_set_reads_yaml_lists_like_the_comma_form(cli):
    assert print_config(cli, "hidden=[128,128]")["agent"]["hidden"] == [128, 128]
    assert print_config(cli, "hidden=[128, 128]") == print_config(cli, "hidden=128,128")
    assert print_config(cli, "hidden=[32]")["agent"]["hidden"] == [32]


def test_set_still_reads_floats_bools_ints_and_strings(cli):
    agent = print_config(cli, "lr=1e-3", "gamma=0.99", "double_q=true", "amsgrad=no", "eps_schedule=linear",
                         "memory_size=1e4", "grad_clip=none")["agent"]
    assert agent["lr"] == 1e-3 and isinstance(agent["lr"], float)  # YAML 1.1 reads 1e-3 as a string
    assert agent["gamma"] == 0.99 and agent["double_q"] is True and agent["amsgrad"] is False
    assert agent["eps_schedule"] == "linear" and agent["grad_clip"] == "none"
    assert agent["memory_size"] == 10000 and isinstance(agent["memory_size"], int)


@pytest.mark.parametrize(("args", "fragment"), [
    (["--set", "hidden=[128"], "hidden expects a YAML value"),
    (["--set", "hidden=[1.5]"], "hidden expects a whole number"),
    (["--set", "double_q=maybe"], "double_q expects true or false"),
])
def test_set_bad_yaml_values(cli, tmp_path, args, fragment):
    assert_one_line_error(*cli(["train", "dqn", "CartPole-v0", *args, "--out", tmp_path / "out"]), fragment)
    assert not (tmp_path / "out").exists()


@pytest.fixture
def finished(cli, fake, tmp_path):
    """A complete results folder and its bytes."""
    out = tmp_path / "exp"
    code, _, err = cli([*FAKE, "--out", out, "--quiet"])
    assert code == 0, err
    return out, snapshot(out)


@pytest.mark.slow
@pytest.mark.parametrize(("args", "fragment"), [
    (["dqn", "CartPole-v0", "--seed", "99999999999999999999"], "seed must be <= 2**63 - 1"),
    (["dqn", "CartPole-v0", "--set", "lr=inf"], "lr must be a finite number"),
    (["dqn", "CartPole-v0", "--set", "lr=.nan"], "lr must be a finite number"),
    (["dqn", "CartPole-v0", "--set", "gamma=-.inf"], "gamma must be a finite number"),
    (["dqn", "CartPole-v0", "--set", "memory_size=1000000000"], "replay memory"),
    (["dqn", "CartPole-v0", "--set", "hidden=1000000000"], "parameters and optimizer state"),
    (["reinforce", "Acrobot-v1", "--set", "hidden=1000000000,4"], "activations"),
    (["fake", "CartPole-v0", "--runs", "1000000000", "--episodes", "1000000"], "records"),
])
def test_bad_input_is_refused_before_anything_runs(cli, finished, args, fragment):
    out, before = finished
    code, stdout, err = cli(["train", *args, "--out", out])
    assert_one_line_error(code, stdout, err, fragment)
    if "finite" not in fragment and "seed" not in fragment:  # names the estimate and what the machine has
        assert "GB of memory" in err and "is available" in err
    assert snapshot(out) == before


def test_memory_estimate_grows_with_what_it_holds():
    from gymlab.configs.experiment import resolve_config

    base = resolve_config("dqn", "CartPole-v0", overrides=[("runs", "20"), ("episodes", "500")])
    small = memory.estimate(base, 4, 2, 200)
    assert 0 < small["total"] < 2e9  # the study's DQN fits on any machine
    bigger = memory.estimate(base.with_agent(memory_size=1_000_000), 4, 2, 200)
    assert bigger["replay memory"] == 100 * small["replay memory"] and bigger["total"] > small["total"]
    assert memory.estimate(base.replace(runs=40), 4, 2, 200)["total"] > small["total"]
    reinforce = memory.estimate(resolve_config("reinforce", "CartPole-v0"), 4, 2, 200)
    assert "episode buffers" in reinforce and "replay memory" not in reinforce
    assert memory.available_bytes() > 0


def test_check_fits_compares_with_what_is_available(monkeypatch):
    from gymlab.configs.experiment import resolve_config

    cfg = resolve_config("dqn", "CartPole-v0", overrides=[("runs", "2"), ("episodes", "10"), ("hidden", "[8]"),
                                                          ("memory_size", "200")])
    memory.check_fits(cfg)
    monkeypatch.setattr(memory, "available_bytes", lambda: 1000)
    with pytest.raises(memory.ExperimentError, match="needs about .* but 0.0 MB is available"):
        memory.check_fits(cfg)


def test_train_ends_with_the_summary_table(cli, fake, tmp_path):
    out = tmp_path / "exp"
    code, stdout, err = cli([*FAKE, "--out", out])
    assert code == 0, err
    summary = json.loads((out / "summary.json").read_text())
    conv, solve = summary["converged"], summary["solve"]
    assert f"{conv['mean']:.2f} ± {conv['std']:.2f}" in stdout
    assert f"[{conv['ci_low']:.2f}, {conv['ci_high']:.2f}]" in stdout
    assert f"{solve['n_solved']}/{solve['n_runs']}" in stdout and "episodes to solve" in stdout
    code, stdout, _ = cli([*FAKE, "--out", out, "--json"])
    report = json.loads(stdout)
    assert code == 0 and report["summary"]["converged"] == pytest.approx(conv)
    assert report["result"]["runs solved"] == f"{solve['n_solved']}/{solve['n_runs']}"
    assert any(v == f"{conv['mean']:.2f} ± {conv['std']:.2f}" for v in report["result"].values())
