"""Reading results folders for plots and reports, and naming them by what differs in their configs.

Reads saved results only, through `gymlab.store.results.load` (never agent code). Every problem
with a folder is a one-line `GymlabError` naming the folder.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from os import PathLike
from pathlib import Path
from typing import Any

import pandas as pd

from gymlab.envs.specs import get_spec
from gymlab.errors import GymlabError
from gymlab.store import results
from gymlab.stats.core import RECORD_COLUMNS


ALGO_NAMES = {"reinforce": "REINFORCE", "dqn": "DQN"}


def display_name(algo: str) -> str:
    """"REINFORCE" / "DQN" as the study writes them; other names unchanged."""
    return ALGO_NAMES.get(algo, algo)


@dataclasses.dataclass(frozen=True)
class Experiment:
    """One results folder: its path, resolved config, metadata and records (one row per run, episode)."""

    path: Path
    config: dict
    metadata: dict
    records: pd.DataFrame

    @property
    def env(self) -> str:
        """The environment id of the experiment."""
        return str(self.config["env"])

    @property
    def algo(self) -> str:
        """The algorithm name of the experiment ("reinforce" or "dqn")."""
        return str(self.config.get("algo", "?"))

    @property
    def name(self) -> str:
        """"DQN on CartPole-v0"."""
        return f"{display_name(self.algo)} on {self.env}"


def load_experiment(path: str | PathLike) -> Experiment:
    """Read and check one results folder; GymlabError (one line) if it is missing, empty or damaged."""
    path = Path(path)
    if not path.is_dir():
        raise GymlabError(f"{path}: no such results folder")
    if not any(path.iterdir()):
        raise GymlabError(f"{path}: empty folder, not a results folder")
    res = results.load(path)  # ExperimentError (a GymlabError) with one line if damaged or unfinished
    config, metadata, records = res.config, res.metadata, res.records
    if not isinstance(config, dict) or "env" not in config:
        raise GymlabError(f"{path}: config.yaml has no 'env'")
    try:
        get_spec(str(config["env"]))
    except ValueError as exc:
        raise GymlabError(f"{path}: {exc}") from None
    missing = [c for c in RECORD_COLUMNS if c not in records.columns]
    if missing:
        raise GymlabError(f"{path}: records.parquet lacks columns {', '.join(missing)}")
    if records.empty:
        raise GymlabError(f"{path}: records.parquet has no episodes")
    return Experiment(path, config, dict(metadata or {}), records)


def load_experiments(paths: Sequence[str | PathLike]) -> list[Experiment]:
    """`load_experiment` of each path; GymlabError if none is given."""
    if not paths:
        raise GymlabError("no results folder given")
    return [load_experiment(p) for p in paths]


def _flatten(config: dict, prefix: str = "") -> dict[str, Any]:
    """Nested config as {"agent.lr": 0.001, ...}."""
    flat: dict[str, Any] = {}
    for key, value in config.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            flat.update(_flatten(value, f"{name}."))
        else:
            flat[name] = value
    return flat


def config_differences(configs: Sequence[dict], ignore: Sequence[str] = ()) -> list[dict[str, Any]]:
    """For each config, the (flattened) keys, except `ignore`, whose values are not the same in all."""
    flats = [{k: v for k, v in _flatten(c).items() if k not in ignore} for c in configs]
    keys = sorted(set().union(*flats)) if flats else []
    varying = [k for k in keys if len({repr(f.get(k)) for f in flats}) > 1]
    return [{k: f.get(k) for k in varying} for f in flats]


def difference_labels(experiments: Sequence[Experiment], ignore: Sequence[str] = ()) -> list[str]:
    """Labels such as "agent.lr=0.001" from what differs between configs; the folder name otherwise."""
    diffs = config_differences([e.config for e in experiments], ignore)
    labels = [", ".join(f"{k}={v}" for k, v in d.items()) or e.path.name for d, e in zip(diffs, experiments)]
    if len(set(labels)) < len(labels):  # identical configs: only the folder tells them apart
        labels = [f"{lab} ({e.path.name})" if lab != e.path.name else lab for lab, e in zip(labels, experiments)]
    return labels
