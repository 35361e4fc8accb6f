"""Small synthetic results folders in the documented layout (config.yaml, metadata.json, records.parquet)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from gymlab.envs.specs import get_spec


def synthetic_records(env: str, runs: int = 4, episodes: int = 150, speed: float = 1.0, seed: int = 0,
                      nonfinite: tuple[int, ...] = ()) -> pd.DataFrame:
    """Learning curves moving from a bad length to the solved side of the env's threshold."""
    spec = get_spec(env)
    rng = np.random.default_rng(seed)
    start, goal = (20.0, spec.max_episode_steps) if spec.length_goal == "max" else (spec.max_episode_steps, 80.0)
    rows = []
    for run in range(runs):
        progress = 1 - np.exp(-speed * (1 + 0.2 * run) * np.arange(episodes) / 30)
        length = np.clip(start + (goal - start) * progress + rng.normal(0, 3, episodes), 1, spec.max_episode_steps)
        length = np.round(length).astype(np.int32)
        finite = np.ones(episodes, bool)
        if run in nonfinite:
            finite[episodes // 2:] = False
        rows.append(pd.DataFrame({
            "run": run, "episode": np.arange(episodes), "length": length,
            "return": length.astype(np.float32) * (1 if spec.length_goal == "max" else -1),
            "cum_steps": np.cumsum(length).astype(np.int32), "loss": np.float32(0.1),
            "value_mean": np.float32(1.0), "finite": finite,
        }))
    return pd.concat(rows, ignore_index=True)


def write_folder(path: Path, algo: str, env: str, agent: dict | None = None, metadata: dict | None = None,
                 records: pd.DataFrame | None = None, **kwargs) -> Path:
    """A results folder with `records` (default: `synthetic_records(env, **kwargs)`); returns its path."""
    path.mkdir(parents=True, exist_ok=True)
    records = synthetic_records(env, **kwargs) if records is None else records
    config = {"algo": algo, "env": env, "preset": None, "runs": int(records["run"].nunique()),
              "episodes": int(records["episode"].nunique()), "seed": 0, "chunk_episodes": 50,
              "agent": agent or {"lr": 1e-3}}
    meta = {"versions": {"gymlab": "0.1.0", "jax": "0.10.2", "gymnasium": "1.2.0", "python": "3.11.9"},
            "machine": {"cpu": "test cpu", "cpu_count": 2, "jax_backend": "cpu", "jax_devices": 2},
            "wall_time_s": 12.5, "compile_time_s": 3.25, "status": "complete"}
    meta.update(metadata or {})
    (path / "config.yaml").write_text(yaml.safe_dump(config))
    (path / "metadata.json").write_text(json.dumps(meta))
    records.to_parquet(path / "records.parquet")
    return path


def constant_records(lengths: list[float], episodes: int = 120) -> pd.DataFrame:
    """Runs whose every episode has the given length (one run per entry): converged means known exactly."""
    rows = [pd.DataFrame({"run": run, "episode": np.arange(episodes), "length": np.int32(n),
                          "return": np.float32(n), "cum_steps": (np.arange(1, episodes + 1) * n).astype(np.int32),
                          "loss": np.float32(0.0), "value_mean": np.float32(0.0), "finite": True})
            for run, n in enumerate(lengths)]
    return pd.concat(rows, ignore_index=True)


@pytest.fixture(scope="module")
def folders(tmp_path_factory):
    """Four experiments of the study: REINFORCE and DQN on CartPole-v0 and Acrobot-v1 (DQN faster)."""
    tmp_path = tmp_path_factory.mktemp("study")
    return {
        ("reinforce", "CartPole-v0"): write_folder(tmp_path / "rf_cp", "reinforce", "CartPole-v0", speed=0.5),
        ("dqn", "CartPole-v0"): write_folder(tmp_path / "dqn_cp", "dqn", "CartPole-v0", speed=2.0, seed=1,
                                             agent={"lr": 1e-4, "hidden": 64}),
        ("reinforce", "Acrobot-v1"): write_folder(tmp_path / "rf_ac", "reinforce", "Acrobot-v1", speed=0.5, seed=2,
                                                  nonfinite=(3,)),
        ("dqn", "Acrobot-v1"): write_folder(tmp_path / "dqn_ac", "dqn", "Acrobot-v1", speed=2.0, seed=3,
                                            agent={"lr": 1e-4, "hidden": 128}),
    }


@pytest.fixture
def make_folder():
    """`write_folder`, for tests that need their own folders."""
    return write_folder


@pytest.fixture
def constant():
    """`constant_records`, for folders with exactly known converged means."""
    return constant_records
