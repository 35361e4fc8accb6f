"""Fixtures of the experiments tests: the fake algorithm wired into the runner, a CLI runner, and one
small real REINFORCE results folder shared by the evaluate/render/load tests."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
import fake_algo  # noqa: E402

from gymlab.configs import algorithms  # noqa: E402


class FakeWiring:
    """Which fake batched trainers were made, and a hook run before each of their chunks."""

    def __init__(self):
        self.batched: list[fake_algo.BatchedTrainer] = []
        self.before_chunk = None


@pytest.fixture
def fake(monkeypatch) -> FakeWiring:
    """Algorithm "fake" resolves to tests/experiments/fake_algo.py (real algorithms still work)."""
    wiring = FakeWiring()
    real_get, real_batched, real_preset = algorithms.get_algo, algorithms.batched, algorithms.get_preset

    def batched(trainer):
        if not isinstance(trainer, fake_algo.Trainer):
            return real_batched(trainer)
        b = fake_algo.BatchedTrainer(trainer)
        b.before_chunk = wiring.before_chunk
        wiring.batched.append(b)
        return b

    def preset(algo, env, name):
        if algo != "fake":
            return real_preset(algo, env, name)
        if name in (None, "default"):
            return "default", {}
        if name == "fast":
            return "fast", {"lr": 0.5, "episodes": 8}
        raise ValueError(f"unknown preset {name!r} for fake on {env}")

    monkeypatch.setattr(algorithms, "get_algo", lambda name: fake_algo if name == "fake" else real_get(name))
    monkeypatch.setattr(algorithms, "batched", batched)
    monkeypatch.setattr(algorithms, "get_preset", preset)
    return wiring


@pytest.fixture
def cli(capsys):
    """run(args) -> (exit code, stdout, stderr) of `gymlab args` in this process."""
    from gymlab import cli as cli_mod

    def run(args):
        capsys.readouterr()
        with pytest.raises(SystemExit) as exit_info:
            cli_mod.main([str(a) for a in args])
        out, err = capsys.readouterr()
        code = exit_info.value.code
        return (0 if code is None else code), out, err

    return run


@pytest.fixture(scope="session")
def trained_dir(tmp_path_factory) -> Path:
    """A complete real REINFORCE folder: 2 runs × 6 episodes on CartPole-v0."""
    from gymlab.configs.experiment import resolve_config
    from gymlab.experiments.runner import run_experiment

    out = tmp_path_factory.mktemp("trained") / "reinforce"
    config = resolve_config("reinforce", "CartPole-v0", overrides=[("runs", "2"), ("episodes", "6"),
                                                                  ("chunk_episodes", "2")])
    return run_experiment(config, out, progress=False, quiet=True)
