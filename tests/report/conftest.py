"""Small synthetic results folders in the documented layout (config.yaml, metadata.json, records.parquet)."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
import yaml

from gymlab.envs.specs import get_spec
from gymlab.report.study import RESULTS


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
                 records: pd.DataFrame | None = None, exp_seed: int = 0, preset: str | None = None,
                 **kwargs) -> Path:
    """A results folder with `records` (default: `synthetic_records(env, **kwargs)`), the experiment seed
    `exp_seed` and `preset` in its config; returns its path."""
    path.mkdir(parents=True, exist_ok=True)
    records = synthetic_records(env, **kwargs) if records is None else records
    config = {"algo": algo, "env": env, "preset": preset, "runs": int(records["run"].nunique()),
              "episodes": int(records["episode"].nunique()), "seed": exp_seed, "chunk_episodes": 50,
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
    """Four experiments of the study with its setup: REINFORCE and DQN on CartPole-v0 and Acrobot-v1 (DQN faster)."""
    tmp_path = tmp_path_factory.mktemp("study")

    def study(name, algo, env, **kwargs):
        return write_folder(tmp_path / name, algo, env, preset="study", agent=RESULTS[algo, env].values, **kwargs)

    return {
        ("reinforce", "CartPole-v0"): study("rf_cp", "reinforce", "CartPole-v0", speed=0.5),
        ("dqn", "CartPole-v0"): study("dqn_cp", "dqn", "CartPole-v0", speed=2.0, seed=1),
        ("reinforce", "Acrobot-v1"): study("rf_ac", "reinforce", "Acrobot-v1", speed=0.5, seed=2, nonfinite=(3,)),
        ("dqn", "Acrobot-v1"): study("dqn_ac", "dqn", "Acrobot-v1", speed=2.0, seed=3),
    }


@pytest.fixture
def make_folder():
    """`write_folder`, for tests that need their own folders."""
    return write_folder


@pytest.fixture
def constant():
    """`constant_records`, for folders with exactly known converged means."""
    return constant_records


def sweep_records(env: str, runs: int, episodes: int, level: float, seed: int, unstable: int = 0) -> pd.DataFrame:
    """Runs rising to a plateau `level` (0: the worst length, 1: the best) of the way, spread over runs by
    draws from `seed` alone (so cells with one seed have paired runs); the last `unstable` runs diverge
    halfway (non-finite from then on, their lengths collapsing)."""
    spec = get_spec(env)
    rng = np.random.default_rng(seed)
    worst, best = (10.0, spec.max_episode_steps) if spec.length_goal == "max" else (spec.max_episode_steps, 70.0)
    t = np.arange(episodes)
    frames = []
    for run in range(runs):
        z, rate, noise = rng.normal(), 8 / episodes * np.exp(0.3 * rng.normal()), rng.normal(0, 8, episodes)
        plateau = worst + (best - worst) * np.clip(level + 0.15 * z, 0.02, 1.0)
        length = worst + (plateau - worst) * (1 - np.exp(-rate * t)) + noise
        finite = np.ones(episodes, bool)
        if run >= runs - unstable:
            finite[episodes // 2:] = False
            length[episodes // 2:] = worst + rng.normal(0, 3, episodes - episodes // 2)
        frames.append(synthetic_records(env, runs=1, episodes=episodes).assign(
            run=run, length=np.clip(np.round(length), 1, spec.max_episode_steps).astype(np.int32), finite=finite))
    records = pd.concat(frames, ignore_index=True)
    sign = 1 if spec.length_goal == "max" else -1
    return records.assign(**{"return": (sign * records["length"]).astype(np.float32),
                             "cum_steps": records.groupby("run")["length"].cumsum().astype(np.int32)})


def write_sweep(path: Path, algo: str, env: str, grid: dict[str, list], level, runs: int = 6, episodes: int = 300,
                confirm: int = 0, unstable=lambda values: 0, base: dict | None = None, ranking: bool = True) -> Path:
    """A sweep folder over the Cartesian `grid` as `gymlab sweep` writes one: each cell a results folder whose
    runs reach `level(values)` (see `sweep_records`); `unstable(values)` runs of a cell diverge. All cells
    share the records' seed (common random numbers); the confirm phase re-runs the top `confirm` cells of the
    search ranking with another seed. sweep.parquet and ranking.json (unless not `ranking`) come from the
    sweep's own scorer, `gymlab.stats.sweep_scores`."""
    import itertools

    from gymlab.stats import core as stats
    from gymlab.stats import sweep_scores
    from gymlab.store import files

    keys = list(grid)
    name = lambda values: ",".join(f"{k}={v}" for k, v in values.items())  # noqa: E731
    combos = (dict(zip(keys, combo)) for combo in itertools.product(*grid.values()))
    cells = [{"name": name(v), "values": v} for v in combos]
    base = base or {"lr": 1e-4, "gamma": 1.0, "hidden": [64]}
    higher = get_spec(env).length_goal == "max"

    def phase_rows(chosen: list[dict], phase: str, seed: int) -> pd.DataFrame:
        frames = []
        for c in chosen:
            folder = path / ("cells" if phase == "search" else "confirm") / c["name"]
            records = sweep_records(env, runs, episodes, level(c["values"]), seed, unstable(c["values"]))
            write_folder(folder, algo, env, agent={**base, **c["values"]}, records=records, exp_seed=seed)
            (folder / "summary.json").write_text(json.dumps(stats.summarize(SimpleNamespace(
                config={"algo": algo, "env": env}, metadata={}, records=records))))
            frames.append(sweep_scores.run_rows(records, env, c["name"], phase, c["values"]))
        return pd.concat(frames, ignore_index=True)

    rows = phase_rows(cells, "search", seed=0)
    ranked = sweep_scores.search_ranking(rows, cells, higher)
    if confirm:
        top = {s["cell"] for s in ranked["cells"][:confirm]}
        chosen = [c for c in cells if c["name"] in top]
        confirm_rows = phase_rows(chosen, "confirm", seed=100)
        ranked["confirm"] = sweep_scores.confirm_phase(confirm_rows, chosen, higher, confirm, 100)
        rows = pd.concat([rows, confirm_rows], ignore_index=True)
    spec = {"algo": algo, "env": env, "preset": "study", "runs": runs, "episodes": episodes, "seed": 0,
            "mode": "grid", "keys": keys, "cells": cells, "base": base, "confirm": confirm}
    (path / "sweep.yaml").write_text(yaml.safe_dump(spec, sort_keys=False))
    rows.to_parquet(path / "sweep.parquet", index=False)
    if ranking:
        files.write_json(path / "ranking.json", ranked)
    return path


def lr_level(values: dict) -> float:
    """How far runs get, peaking at lr = 1e-3 (a decade away: about a third of the way)."""
    return float(np.exp(-((np.log10(values["lr"]) + 3) ** 2) * 1.1))


@pytest.fixture(scope="module")
def lr_sweep(tmp_path_factory):
    """DQN on CartPole-v0 over lr in {1e-4, 3e-4, 1e-3, 3e-3}, 6 runs, top 2 confirmed; 2 runs of 3e-3 diverge."""
    return write_sweep(tmp_path_factory.mktemp("sweep") / "lr", "dqn", "CartPole-v0",
                       {"lr": [1e-4, 3e-4, 1e-3, 3e-3]}, lr_level, confirm=2, unstable=lambda v: 2 * (v["lr"] > 2e-3))


@pytest.fixture(scope="module")
def grid_sweep(tmp_path_factory):
    """REINFORCE on Acrobot-v1 over lr x gamma (3 x 2), no confirm phase."""
    return write_sweep(tmp_path_factory.mktemp("sweep") / "grid", "reinforce", "Acrobot-v1",
                       {"lr": [5e-4, 8e-4, 1e-3], "gamma": [0.99, 1.0]},
                       lambda v: lr_level(v) * (1.0 if v["gamma"] == 1.0 else 0.7), runs=5,
                       base={"lr": 8e-4, "gamma": 1.0, "hidden": [128]})


@pytest.fixture
def make_sweep():
    """`write_sweep`, for tests that need their own sweep folders."""
    return write_sweep
