"""Reading a sweep folder (sweep.yaml, sweep.parquet, ranking.json, cells/) for figures and the report.

Layout (docs/architecture.md, "a sweep folder"): `DIR/sweep.yaml` the resolved spec, `DIR/sweep.parquet`
one row per (cell, run) with phase "search" or "confirm" (with successive halving also "rungs": one per
(cell, run, rung reached), and columns rung and episodes), `DIR/cells/<name>/` and `DIR/confirm/<name>/`
ordinary results folders, `DIR/ranking.json` the sweep's scores (optional here: without it
`stats.sweep_scores.read_ranking` computes them from sweep.parquet). Every problem is a one-line `GymlabError`.
"""

from __future__ import annotations

import dataclasses
import math
from os import PathLike
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

from gymlab.envs.specs import EnvSpec, get_spec
from gymlab.errors import GymlabError
from gymlab.store import records
from gymlab.store.files import load_yaml_config, read_json_object

if TYPE_CHECKING:
    import pandas as pd

SPEC_FILE, ROWS_FILE, RANKING_FILE = "sweep.yaml", "sweep.parquet", "ranking.json"
PHASE_DIRS = {"search": "cells", "confirm": "confirm"}  # where each phase's cell folders are
SPEC_KEYS = ("algo", "env", "runs", "episodes", "keys", "cells")
ROW_COLUMNS = ("cell", "phase", "run", "converged_mean", "mean_all", "solved", "episodes_to_solve", "finite")


def is_sweep(path: str | PathLike) -> bool:
    """Whether `path` is a sweep folder (it holds sweep.yaml)."""
    return (Path(path) / SPEC_FILE).is_file()


@dataclasses.dataclass(frozen=True, eq=False)
class Sweep:
    """One sweep folder: the resolved spec (sweep.yaml), the per-(cell, run) rows (sweep.parquet) and
    ranking.json (None if absent)."""

    path: Path
    spec: dict
    rows: pd.DataFrame
    ranking: dict | None

    @property
    def env(self) -> str:
        """The environment id the sweep trained on."""
        return str(self.spec["env"])

    @property
    def algo(self) -> str:
        """The algorithm the sweep trained."""
        return str(self.spec["algo"])

    @property
    def env_spec(self) -> EnvSpec:
        """The environment's time limit and solve criterion."""
        return get_spec(self.env)

    @property
    def keys(self) -> list[str]:
        """The swept keys, in the spec's order."""
        return [str(k) for k in self.spec["keys"]]

    @property
    def axes(self) -> list[str]:
        """The swept keys that vary independently: of tied keys (spec "ties"), the first only."""
        followers = {str(k) for names in self.spec.get("ties") or [] for k in names[1:]}
        return [k for k in self.keys if k not in followers]

    def axis_label(self, key: str) -> str:
        """"lr_policy = lr_value" for the first of tied keys, else the key."""
        tie = next((names for names in self.spec.get("ties") or [] if str(names[0]) == key), [key])
        return " = ".join(map(str, tie))

    @property
    def cells(self) -> list[str]:
        """The names of the cells (folders under `path`/cells), in the spec's order."""
        return [str(c["name"]) for c in self.spec["cells"]]

    @property
    def cell_values(self) -> dict[str, dict[str, Any]]:
        """{cell name: {key: value}} in the spec's order."""
        return {str(c["name"]): dict(c["values"]) for c in self.spec["cells"]}

    @property
    def base(self) -> dict:
        """The agent config every cell starts from (the preset's values)."""
        base = self.spec.get("base") or self.spec.get("agent") or {}
        return dict(base.get("agent", base)) if isinstance(base, dict) else {}

    def preset_value(self, key: str) -> Any:
        """The preset's value of a swept key (None if the base config does not hold it)."""
        return self.base.get(key.removeprefix("agent."))

    @property
    def halving(self) -> dict | None:
        """Successive halving's plan (sweep.yaml "halving": eta, rungs, episodes, survivors), None without."""
        plan = self.spec.get("halving")
        return plan if isinstance(plan, dict) else None

    @property
    def rank_by(self) -> str:
        """What ranks the cells: "iqm" (the default) or "mean" (sweep.yaml "rank_by")."""
        return str(self.spec.get("rank_by", "iqm"))

    def phase_rows(self, phase: str) -> pd.DataFrame:
        """The rows of one phase ("search", "confirm", or with halving "rungs": every cell at every rung it
        reached, scored on that rung's episodes)."""
        return self.rows[self.rows["phase"] == phase]

    def cell_dir(self, name: str, phase: str = "search") -> Path:
        """The results folder of a cell: cells/<name> (search) or confirm/<name>."""
        return self.path / PHASE_DIRS[phase] / name

    def confirm_seed(self) -> int | None:
        """The seed of the confirm phase's runs, from a confirm folder's config.yaml (None if there is none)."""
        folders = [self.cell_dir(name, "confirm") for name in dict.fromkeys(self.phase_rows("confirm")["cell"])]
        config = next((f / "config.yaml" for f in folders if (f / "config.yaml").is_file()), None)
        return None if config is None else load_yaml_config(config).get("seed")


def _fail(path: Path, what: str) -> GymlabError:
    return GymlabError(f"{path}: {what}")


def _read_spec(path: Path) -> dict:
    """sweep.yaml, checked for the keys figures and the report need."""
    file = path / SPEC_FILE
    try:
        spec = yaml.safe_load(file.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as exc:
        raise _fail(file, f"cannot read: {str(exc).strip().splitlines()[0]}") from None
    if not isinstance(spec, dict):
        raise _fail(file, "does not hold a mapping")
    missing = [k for k in SPEC_KEYS if k not in spec]
    if missing:
        raise _fail(file, f"lacks the keys {', '.join(missing)}")
    if not isinstance(spec["keys"], list) or not spec["keys"]:
        raise _fail(file, "'keys' must be a non-empty list of swept keys")
    cells = spec["cells"]
    if not isinstance(cells, list) or not cells or not all(
            isinstance(c, dict) and "name" in c and isinstance(c.get("values"), dict) for c in cells):
        raise _fail(file, "'cells' must be a non-empty list of {name, values}")
    for c in cells:
        absent = [k for k in spec["keys"] if k not in c["values"]]
        if absent:
            raise _fail(file, f"cell {c['name']!r} has no value for {', '.join(map(str, absent))}")
    try:
        get_spec(str(spec["env"]))
    except ValueError as exc:
        raise _fail(file, str(exc)) from None
    return spec


def _read_rows(path: Path, spec: dict) -> pd.DataFrame:
    """sweep.parquet, checked for the documented columns and for cells the spec names."""
    file = path / ROWS_FILE
    try:
        rows = records.read_table(file, "rerun the sweep command to remake it").to_pandas()
    except FileNotFoundError:
        raise _fail(path, f"missing {ROWS_FILE}; rerun the sweep command to resume") from None
    except GymlabError:  # damaged inside: the checksum's one line
        raise
    except Exception as exc:  # pyarrow raises ArrowInvalid, OSError, ... for a damaged file
        text = str(exc).strip().splitlines()
        raise _fail(file, f"cannot read: {text[0] if text else type(exc).__name__}") from None
    missing = [c for c in (*ROW_COLUMNS, *spec["keys"]) if c not in rows.columns]
    if missing:
        raise _fail(file, f"lacks the columns {', '.join(map(str, missing))}")
    unknown = sorted(set(rows["cell"].astype(str)) - {str(c["name"]) for c in spec["cells"]})
    if unknown:
        raise _fail(file, f"has rows of cells sweep.yaml does not name: {', '.join(unknown[:3])}")
    rows = rows.assign(cell=rows["cell"].astype(str), finite=rows["finite"].astype(bool),
                       solved=rows["solved"].astype(bool))
    return rows.sort_values(["phase", "cell", "run"], kind="stable").reset_index(drop=True)


def _read_ranking(path: Path) -> dict | None:
    """ranking.json as a dict, None if absent."""
    file = path / RANKING_FILE
    return read_json_object(file, "sweep ranking") if file.is_file() else None


def load_sweep(path: str | PathLike) -> Sweep:
    """Read and check a sweep folder; GymlabError (one line, naming the file) if it is damaged."""
    path = Path(path)
    if not path.is_dir():
        raise GymlabError(f"{path}: no such sweep folder")
    if not is_sweep(path):
        raise _fail(path, f"not a sweep folder (no {SPEC_FILE})")
    spec = _read_spec(path)
    return Sweep(path, spec, _read_rows(path, spec), _read_ranking(path))


def as_number(value: Any) -> float | None:
    """`value` as a float if it is a real number or a numeric string (not a bool), else None."""
    if isinstance(value, bool):
        return None
    try:
        number = float(value)
    except (TypeError, ValueError):
        return None
    return number if math.isfinite(number) else None
