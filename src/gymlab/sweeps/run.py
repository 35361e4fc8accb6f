"""Sweeps: every cell x every run of a compile group trained in one program, through the runner.

    from gymlab.sweeps.run import run_sweep
    made = run_sweep("dqn", "CartPole-v0", "sweeps/lr", grid={"lr": [1e-4, 5e-4, 1e-3]}, runs=20,
                     episodes=500, confirm=2)
    run_sweep("reinforce", "Acrobot-v1", "sweeps/alpha", grid={"lr_policy,lr_value": [5e-4, 8e-4]})  # tied keys
    made["ranking"]        # what DIR/ranking.json holds; DIR/sweep.parquet one row per (cell, run)

Cells that differ only in numeric (float) hyperparameters share one compiled program: their values
travel in the carries (`carry["hp"]`), the runs of all cells are one batch, and every cell uses the
same run keys (common random numbers: run i of every cell starts from `agents.run_key(seed, i)`), so
a cell's folder is bit for bit what `gymlab train` with the cell's values writes. Each compile group
trains in `DIR/groups/<phase>-g<i>/` with the runner's chunks, checkpoint and resume; when it ends its
cells are written as normal results folders. The folder layout is in docs/architecture.md (sweeps).
On a Ray backend (`backend=`) a group's runs go to the workers in units of whole cells (units.unit_runs)
and the driver writes the same folder, so a sweep started on one backend finishes on the other.
"""

from __future__ import annotations

import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from gymlab.configs import experiment as config_mod
from gymlab.configs.experiment import ExperimentConfig
from gymlab.envs.specs import get_spec
from gymlab.errors import ExperimentError
from gymlab.experiments import runner
from gymlab.stats import core as stats
from gymlab.stats import sweep_scores as sweep_score
from gymlab.store import files as _io
from gymlab.store import lock as _lock
from gymlab.store import records as records_mod
from gymlab.store import results
from gymlab.sweeps import groups, halving
from gymlab.sweeps import spec as spec_mod

SPEC_FILE = "sweep.yaml"


def run_sweep(algo: str, env: str, out: str | Path, *, progress: bool = True, quiet: bool = False,
              backend: Any = None, **request: Any) -> dict[str, Any]:
    """Resolve (`resolve`'s keywords: grid, random, space, preset, runs, confirm, ...), check and run (or
    resume, or find complete) a sweep in `out`, as `gymlab sweep` does; {"out", "spec", "rows" (DataFrame
    of sweep.parquet), "ranking"}. `backend` trains the compile groups (default: this process; see
    backends.local.open_backend)."""
    return execute(resolve(algo, env, **request), out, progress=progress, quiet=quiet, backend=backend)


def resolve(algo: str, env: str, *, grid: dict[str, list[Any]] | None = None, random: int = 0,
            space: dict[str, str] | None = None, preset: str | None = None, config_file: str | Path | None = None,
            overrides: list[tuple[str, Any]] | dict | None = None, runs: int | None = None,
            episodes: int | None = None, seed: int | None = None, spec_file: str | Path | None = None,
            confirm: int = 0, yes: bool = False, halving: int = 0, rungs: int | None = None,
            rank_by: str | None = None) -> dict[str, Any]:
    """The resolved, checked spec of `run_sweep`'s arguments (nothing is run or written); `halving` ETA
    (with `rungs`) makes the search successive halving (sweeps/halving.py)."""
    sets = list(overrides.items()) if isinstance(overrides, dict) else list(overrides or [])
    sets += [(k, v) for k, v in (("runs", runs), ("episodes", episodes), ("seed", seed)) if v is not None]
    request = spec_mod.SweepRequest(
        algo=algo, env=env, preset=preset, config_file=None if config_file is None else str(config_file),
        overrides=sets, grid={k if isinstance(k, str) else ",".join(k): list(v) for k, v in (grid or {}).items()},
        random=random, space=dict(space or {}),
        confirm=confirm, yes=yes, halving=halving, rungs=rungs, rank_by=rank_by)
    if spec_file is not None:
        request = spec_mod.load_spec_file(spec_file, request)
    return spec_mod.resolve_spec(request)


def execute(spec: dict[str, Any], out: str | Path, progress: bool = True, quiet: bool = False,
            backend: Any = None, adopt: Sequence[tuple[Path, ExperimentConfig]] = ()) -> dict[str, Any]:
    """Run the resolved `spec` in `out` (one writer: the folder's lock); see `run_sweep`. `adopt`: complete
    experiment folders with their configs; a search cell whose config equals one is copied from it, not
    trained (reproduce's study experiments), as long as the search has not begun training."""
    out = Path(out)
    _check_folder(out, spec)
    out.mkdir(parents=True, exist_ok=True)
    with _lock.exclusive(out):
        if _check_folder(out, spec) == "new":
            _io.write_yaml(out / SPEC_FILE, spec)
        adopted = adopt_cells(spec, out, adopt)
        higher, by = stats.higher_is_better(get_spec(spec["env"])), spec_mod.rank_by(spec)
        rung_rows = None
        if spec.get("halving"):
            rows, rung_rows = halving.search(spec, out, higher, progress, quiet, backend)
            ranking = sweep_score.halving_ranking(rung_rows, spec["cells"], higher, spec["halving"], by)
        else:
            rows = train_phase(spec, out, "search", spec["cells"], spec["seed"], progress, quiet, backend)
            ranking = sweep_score.search_ranking(rows, spec["cells"], higher, by)
        if spec["confirm"]:
            top = {s["cell"] for s in ranking["cells"][: spec["confirm"]]}
            chosen = [c for c in spec["cells"] if c["name"] in top]
            confirm_rows = train_phase(spec, out, "confirm", chosen, confirm_seed(spec), progress, quiet, backend)
            ranking["confirm"] = sweep_score.confirm_phase(confirm_rows, chosen, higher, spec["confirm"],
                                                           confirm_seed(spec), by)
            rows = pd.concat([rows, confirm_rows], ignore_index=True)
        if rung_rows is not None:
            rows = pd.concat([rows, rung_rows], ignore_index=True)
        records_mod.write_frame(out / "sweep.parquet", rows)
        _io.write_json(out / "ranking.json", ranking)
    return {"out": out, "spec": spec, "rows": rows, "ranking": ranking, "adopted": adopted}


def adopt_cells(spec: dict[str, Any], out: Path, experiments: Sequence[tuple[Path, ExperimentConfig]]
                ) -> list[tuple[str, Path]]:
    """Copy into `out` every complete experiment folder whose config equals a search cell's (the same
    config: the same run keys and bits), before the search trains; the (cell, source folder) pairs copied."""
    if not experiments or (out / "groups").exists():  # a search that began training resumes as it began
        return []
    base = spec_mod.spec_base(spec)
    copied = []
    for cell in spec["cells"]:
        target = out / groups.PHASE_DIRS["search"] / cell["name"]
        config = spec_mod.cell_config(base, cell["values"])
        source = next((f for f, c in experiments if c == config and runner.folder_status(f) == "complete"), None)
        if source is None or runner.folder_status(target) == "complete":
            continue
        staging = target.with_name(f".{target.name}.copy")
        shutil.rmtree(staging, ignore_errors=True)
        shutil.copytree(source, staging, ignore=shutil.ignore_patterns(_lock.LOCK_NAME))
        shutil.rmtree(target, ignore_errors=True)
        staging.rename(target)  # the cell appears whole or not at all
        copied.append((cell["name"], source))
    return copied


def confirm_seed(spec: dict[str, Any]) -> int:
    """The seed of the confirm runs: their keys are disjoint from the search keys."""
    return spec["seed"] + spec_mod.CONFIRM_SEED_OFFSET


def _check_folder(out: Path, spec: dict[str, Any]) -> str:
    """"new" (missing or empty) or "same" (holds this spec); ExperimentError for anything else."""
    if not out.exists() or (out.is_dir() and not any(p.name != _lock.LOCK_NAME for p in out.iterdir())):
        return "new"
    saved_path = out / SPEC_FILE
    if not saved_path.is_file():
        raise ExperimentError(f"{out} exists and is not a gymlab sweep folder; refusing to write into it")
    differ = config_mod.config_differences(config_mod.load_yaml_config(saved_path), spec)
    if differ:
        raise ExperimentError(f"{out} holds a different sweep (differs in {', '.join(differ[:5])}); "
                              "choose another --out")
    return "same"


def train_phase(spec: dict[str, Any], out: Path, phase: str, cells: list[dict[str, Any]], seed: int,
                progress: bool, quiet: bool, where: Any = None) -> pd.DataFrame:
    """Train (or resume, or skip when complete) every compile group of `cells` on the backend `where` (None:
    this process); their sweep.parquet rows."""
    folders = groups.train_cells(spec, out, phase, cells, seed, progress, quiet, where)
    frames = []
    for cell, folder in zip(cells, folders):
        res = results.load(folder)
        frames.append(sweep_score.run_rows(res.records, spec["env"], cell["name"], phase, cell["values"]))
    return pd.concat(frames, ignore_index=True)
