"""Load a results folder written by the runner.

    from gymlab.experiments import results
    res = results.load("results/dqn-CartPole-v0")      # Results(config, metadata, records, ...)
    res.records                                         # pandas DataFrame, one row per (run, episode)
    res.curves()                                        # per episode: mean, std, count over runs
    res.evaluate(episodes=100)                          # greedy evaluation, one row per run
    params = results.load_params("results/dqn-CartPole-v0", run=0)   # nested dict of numpy arrays

`records` columns: run, episode (both from 0), length, return, cum_steps, loss, value_mean, finite, and
epsilon for DQN. Every problem with the folder is an ExperimentError with a one-line message.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gymlab.store import files as _io
from gymlab.store import trees as _trees
from gymlab.configs.experiment import load_yaml_config
from gymlab.errors import ExperimentError, first_line
from gymlab.store.records import REQUIRED

if TYPE_CHECKING:
    import pandas as pd


@dataclasses.dataclass(frozen=True)
class Results:
    """One experiment folder: resolved config, metadata, per-episode records (and summary, path)."""

    config: dict
    metadata: dict
    records: pd.DataFrame
    summary: dict = dataclasses.field(default_factory=dict)
    path: Path | None = None

    def curves(self) -> pd.DataFrame:
        """Per episode (the index, from 0): mean, std (ddof 1) and count over runs of length and return,
        as columns length_mean, length_std, length_count, return_mean, return_std, return_count."""
        table = self.records.groupby("episode", sort=True)[["length", "return"]].agg(["mean", "std", "count"])
        table.columns = [f"{column}_{stat}" for column, stat in table.columns]
        return table

    def evaluate(self, episodes: int = 100, seed: int = 0) -> pd.DataFrame:
        """Greedy evaluation of every run's final parameters over `episodes` episodes (one row per run:
        mean/std/min/max length, mean return); see experiments/evaluate.py."""
        from gymlab.evaluation import evaluate

        if self.path is None:
            raise ExperimentError("these results have no folder (path) to evaluate")
        try:
            return evaluate.evaluate(self.path, episodes=episodes, seed=seed)
        except ValueError as e:
            raise ExperimentError(first_line(e)) from None


def load(path: str | Path) -> Results:
    """The complete results folder at `path`; ExperimentError if missing, unfinished or damaged."""
    folder = Path(path)
    config, metadata, summary = load_json_files(folder)
    return Results(config=config, metadata=metadata, records=load_records(folder), summary=summary, path=folder)


def load_json_files(path: str | Path) -> tuple[dict, dict, dict]:
    """(config, metadata, summary) of the complete results folder at `path`, without reading the records
    (no pandas: what `gymlab train` prints at its end); ExperimentError as `load`."""
    folder = Path(path)
    if not folder.is_dir():
        raise ExperimentError(f"no results folder at {folder}")
    if not (folder / "config.yaml").is_file():
        raise ExperimentError(f"{folder} is not a gymlab results folder (no config.yaml)")
    config = load_yaml_config(folder / "config.yaml")
    metadata = _load_json(folder / "metadata.json")
    if not (folder / "records.parquet").is_file() or metadata.get("status") != "complete":
        done = metadata.get("episodes_done", 0)
        raise ExperimentError(
            f"{folder} is not finished ({done} of {config.get('episodes', '?')} episodes); "
            f"rerun its train command to resume"
        )
    summary = _load_json(folder / "summary.json") if (folder / "summary.json").is_file() else {}
    return config, metadata, summary


def load_records(path: str | Path) -> pd.DataFrame:
    """records.parquet of the folder `path`, checked for the documented columns."""
    import pandas as pd

    file = Path(path) / "records.parquet"
    try:
        frame = pd.read_parquet(file)
    except FileNotFoundError:
        raise ExperimentError(f"missing {file}") from None
    except Exception as e:  # pyarrow raises ArrowInvalid, OSError, ... for a damaged file
        raise ExperimentError(f"cannot read {file}: {first_line(e)}") from None
    missing = [c for c in REQUIRED if c not in frame.columns]
    if missing:
        raise ExperimentError(f"{file} lacks the columns {', '.join(missing)}")
    return frame


def params_path(path: str | Path, run: int) -> Path:
    """Where the final parameters of `run` are saved."""
    return Path(path) / "params" / f"run_{run:03d}.safetensors"


def load_params_flat(path: str | Path, run: int) -> dict[str, Any]:
    """The final parameters of `run` as {"a/b/c": numpy array}."""
    file = params_path(path, run)
    if not file.is_file():
        raise ExperimentError(f"no parameters for run {run} ({file} is missing)")
    try:
        return _io.read_arrays(file)[0]
    except Exception as e:  # safetensors raises several types for a damaged file
        raise ExperimentError(f"cannot read {file}: {first_line(e)}") from None


def load_params(path: str | Path, run: int) -> dict[str, Any]:
    """The final parameters of `run` as nested dicts of numpy arrays (the saved "a/b/c" names)."""
    return _trees.nest(load_params_flat(path, run))


def _load_json(file: Path) -> dict:
    """A JSON object; ExperimentError if missing or damaged."""
    try:
        data = json.loads(file.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ExperimentError(f"missing {file}") from None
    except (OSError, ValueError) as e:
        raise ExperimentError(f"cannot read {file}: {first_line(e)}") from None
    if not isinstance(data, dict):
        raise ExperimentError(f"{file} does not hold a JSON object")
    return data
