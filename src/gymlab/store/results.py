"""Load a results folder written by the runner: the one `Results` type that plots, reports and the API use.

    from gymlab.store import results
    res = results.load("results/dqn-CartPole-v0")      # Results(config, metadata, records, summary, path)
    res.records                                         # pandas DataFrame, one row per (run, episode)
    res.curves()                                        # per episode: mean, std, count over runs
    res.env, res.algo, res.name, res.env_spec           # "CartPole-v0", "dqn", "DQN on CartPole-v0", EnvSpec
    params = results.load_params("results/dqn-CartPole-v0", run=0)   # nested dict of numpy arrays

`records` columns: `gymlab.record_schema.COLUMNS` (run, episode (both from 0), length, return, cum_steps, loss,
value_mean, finite, and epsilon for DQN). Every problem with the folder is an ExperimentError with a
one-line message naming it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from os import PathLike
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gymlab.errors import ExperimentError, first_line
from gymlab.record_schema import REQUIRED
from gymlab.store import files as _io
from gymlab.store import records as records_mod
from gymlab.store import trees as _trees
from gymlab.store.files import load_yaml_config, read_json_object
from gymlab.store.labels import display_name

# what to do about a folder's file that does not match its checksum
REMEDY = "its results cannot be trusted: train the experiment again into another --out"

if TYPE_CHECKING:
    import pandas as pd

    from gymlab.envs.specs import EnvSpec


@dataclasses.dataclass(frozen=True)
class Results:
    """One experiment folder: resolved config, metadata, per-episode records (and summary, path)."""

    config: dict
    metadata: dict
    records: pd.DataFrame
    summary: dict = dataclasses.field(default_factory=dict)
    path: Path | None = None

    @property
    def env(self) -> str:
        """The environment id of the experiment."""
        return str(self.config["env"])

    @property
    def algo(self) -> str:
        """The algorithm name of the experiment ("reinforce", "dqn", "ppo", ...)."""
        return str(self.config.get("algo", "?"))

    @property
    def name(self) -> str:
        """"DQN on CartPole-v0"."""
        return f"{display_name(self.algo)} on {self.env}"

    @property
    def env_spec(self) -> EnvSpec:
        """The environment's time limit and solve criterion."""
        from gymlab.envs.specs import get_spec

        return get_spec(self.env)

    def curves(self) -> pd.DataFrame:
        """Per episode (the index, from 0): mean, std (ddof 1) and count over runs of length and return,
        as columns length_mean, length_std, length_count, return_mean, return_std, return_count."""
        table = self.records.groupby("episode", sort=True)[["length", "return"]].agg(["mean", "std", "count"])
        table.columns = [f"{column}_{stat}" for column, stat in table.columns]
        return table


def load(path: str | PathLike) -> Results:
    """The complete results folder at `path`, checked (its env known, its records holding the documented
    columns and at least one episode); ExperimentError (one line) if missing, empty, unfinished or damaged."""
    folder = Path(path)
    config, metadata, summary = load_json_files(folder)
    if "env" not in config:
        raise ExperimentError(f"{folder}: config.yaml has no 'env'")
    from gymlab.envs.specs import get_spec

    try:
        get_spec(str(config["env"]))
    except ValueError as exc:
        raise ExperimentError(f"{folder}: {first_line(exc)}") from None
    records = load_records(folder)
    if records.empty:
        raise ExperimentError(f"{folder}: records.parquet has no episodes")
    return Results(config=config, metadata=metadata, records=records, summary=summary, path=folder)


def load_all(paths: Sequence[str | PathLike]) -> list[Results]:
    """`load` of each path; ExperimentError if none is given."""
    if not paths:
        raise ExperimentError("no results folder given")
    return [load(p) for p in paths]


def load_json_files(path: str | PathLike) -> tuple[dict, dict, dict]:
    """(config, metadata, summary) of the complete results folder at `path`, without reading the records
    (no pandas: what `gymlab train` prints at its end); ExperimentError as `load`."""
    folder = Path(path)
    if not folder.is_dir():
        raise ExperimentError(f"no results folder at {folder}")
    if not (folder / "config.yaml").is_file():
        if not any(folder.iterdir()):
            raise ExperimentError(f"{folder}: empty folder, not a results folder")
        raise ExperimentError(f"{folder} is not a gymlab results folder (no config.yaml)")
    config = load_yaml_config(folder / "config.yaml")
    metadata = read_json_object(folder / "metadata.json", "metadata file")
    if not (folder / "records.parquet").is_file() or metadata.get("status") != "complete":
        done = metadata.get("episodes_done", 0)
        raise ExperimentError(
            f"{folder} is not finished ({done} of {config.get('episodes', '?')} episodes); "
            f"rerun its train command to resume"
        )
    summary = read_json_object(folder / "summary.json", "summary file") if (folder / "summary.json").is_file() else {}
    return config, metadata, summary


def load_records(path: str | Path) -> pd.DataFrame:
    """records.parquet of the folder `path`, checked against its checksum and for the documented columns."""
    file = Path(path) / "records.parquet"
    frame = _records_table(file).to_pandas()
    missing = [c for c in REQUIRED if c not in frame.columns]
    if missing:
        raise ExperimentError(f"{file} lacks the columns {', '.join(missing)}")
    return frame


def _records_table(file: Path) -> Any:
    """records_mod.read_table with every problem as one ExperimentError line."""
    try:
        return records_mod.read_table(file, REMEDY)
    except FileNotFoundError:
        raise ExperimentError(f"missing {file}") from None
    except ExperimentError:
        raise
    except Exception as e:  # pyarrow raises ArrowInvalid, OSError, ... for a damaged file
        raise ExperimentError(f"cannot read {file}: {first_line(e)}") from None


def check_files(path: str | Path, runs: int) -> None:
    """Read records.parquet and the parameters of `runs` runs of the folder `path`, without pandas: an
    ExperimentError (one line) for a file that is missing, unreadable or does not match its checksum."""
    _records_table(Path(path) / "records.parquet")
    for run in range(runs):
        load_params_flat(path, run)


def params_path(path: str | Path, run: int) -> Path:
    """Where the final parameters of `run` are saved."""
    return Path(path) / "params" / f"run_{run:03d}.safetensors"


def load_params_flat(path: str | Path, run: int) -> dict[str, Any]:
    """The final parameters of `run` as {"a/b/c": numpy array}."""
    file = params_path(path, run)
    if not file.is_file():
        raise ExperimentError(f"no parameters for run {run} ({file} is missing)")
    try:
        return _io.read_arrays(file, REMEDY)[0]
    except ExperimentError:
        raise
    except Exception as e:  # safetensors raises several types for a damaged file
        raise ExperimentError(f"cannot read {file}: {first_line(e)}") from None


def load_params(path: str | Path, run: int) -> dict[str, Any]:
    """The final parameters of `run` as nested dicts of numpy arrays (the saved "a/b/c" names)."""
    return _trees.nest(load_params_flat(path, run))
