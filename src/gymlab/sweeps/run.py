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

import dataclasses
import functools
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from gymlab.backends import units
from gymlab.configs import algorithms
from gymlab.configs import experiment as config_mod
from gymlab.configs.experiment import ExperimentConfig, structure
from gymlab.envs.specs import get_spec
from gymlab.errors import ExperimentError
from gymlab.experiments import runner
from gymlab.experiments.progress import Say
from gymlab.stats import core as stats
from gymlab.stats import sweep_scores as sweep_score
from gymlab.store import files as _io
from gymlab.store import lock as _lock
from gymlab.store import records as records_mod
from gymlab.store import results
from gymlab.sweeps import spec as spec_mod

SPEC_FILE = "sweep.yaml"
PHASE_DIRS = {"search": "cells", "confirm": "confirm"}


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
            confirm: int = 0, yes: bool = False) -> dict[str, Any]:
    """The resolved, checked spec of `run_sweep`'s arguments (nothing is run or written)."""
    sets = list(overrides.items()) if isinstance(overrides, dict) else list(overrides or [])
    sets += [(k, v) for k, v in (("runs", runs), ("episodes", episodes), ("seed", seed)) if v is not None]
    request = spec_mod.SweepRequest(
        algo=algo, env=env, preset=preset, config_file=None if config_file is None else str(config_file),
        overrides=sets, grid={k if isinstance(k, str) else ",".join(k): list(v) for k, v in (grid or {}).items()},
        random=random, space=dict(space or {}),
        confirm=confirm, yes=yes)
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
        higher = stats.higher_is_better(get_spec(spec["env"]))
        rows = train_phase(spec, out, "search", spec["cells"], spec["seed"], progress, quiet, backend)
        ranking = sweep_score.search_ranking(rows, spec["cells"], higher)
        if spec["confirm"]:
            top = {s["cell"] for s in ranking["cells"][: spec["confirm"]]}
            chosen = [c for c in spec["cells"] if c["name"] in top]
            confirm_rows = train_phase(spec, out, "confirm", chosen, confirm_seed(spec), progress, quiet, backend)
            ranking["confirm"] = sweep_score.confirm_phase(confirm_rows, chosen, higher, spec["confirm"],
                                                           confirm_seed(spec))
            rows = pd.concat([rows, confirm_rows], ignore_index=True)
        _io.write_atomic(out / "sweep.parquet", lambda tmp: rows.to_parquet(tmp, index=False))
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
        target = out / PHASE_DIRS["search"] / cell["name"]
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
    base = spec_mod.spec_base(spec)
    configs = [spec_mod.cell_config(base, c["values"], seed=seed) for c in cells]
    folders = [out / PHASE_DIRS[phase] / c["name"] for c in cells]
    groups = spec_mod.group_cells(configs)
    done = 0
    for g, members in enumerate(groups):
        # cells already complete (a folder copied in: reproduce's study cells) are not trained again, a
        # cell's bits not depending on its group mates; a group that began training resumes as it began
        group_dir = out / "groups" / f"{phase}-g{g}"
        todo = [i for i in members if runner.folder_status(folders[i]) != "complete"]
        if todo and group_dir.exists():
            todo = members
        if todo:
            Say(quiet)(f"{phase}: cells {done + 1}-{done + len(members)} of {len(cells)}, "
                       f"one program (compile group {g + 1} of {len(groups)}; {len(todo)} to train)")
            _train_group(group_dir, [configs[i] for i in todo], [folders[i] for i in todo],
                         progress, quiet, where)
        done += len(members)
    frames = []
    for cell, folder in zip(cells, folders):
        res = results.load(folder)
        frames.append(sweep_score.run_rows(res.records, spec["env"], cell["name"], phase, cell["values"]))
    return pd.concat(frames, ignore_index=True)


def group_config(configs: list[ExperimentConfig], outs: list[Path]) -> ExperimentConfig:
    """The runner's experiment of one compile group: every run of the cells `configs`, its agent the
    group's structure (traced fields at their defaults) and each cell's traced values in `hp` (float32,
    as the group's trainer puts them in the carry; none for a trainer without traced values)."""
    first = configs[0]
    trainer = units.make_trainer(first)
    per_cell = [trainer.hp_values(c.agent) for c in configs] if units.run_hp(first, trainer) else []
    hp = {k: tuple(float(v[k]) for v in per_cell) for k in per_cell[0]} if per_cell else None
    return first.replace(agent=structure(first.agent), runs=first.runs * len(configs),
                         cells=tuple(str(o.name) for o in outs), hp=hp)


def _train_group(folder: Path, configs: list[ExperimentConfig], outs: list[Path], progress: bool, quiet: bool,
                 where: Any = None) -> None:
    """All runs of the cells `configs` (one compile group) as one runner experiment in `folder`, on the
    backend `where` (None: this process). Every cell uses the same run keys (common random numbers)."""
    first = configs[0]
    keys = np.tile(np.asarray(algorithms.run_keys(first.seed, first.runs)), (len(configs), 1))
    finish = functools.partial(_write_cells, configs, outs)
    runner.run_experiment(group_config(configs, outs), folder, progress=progress, quiet=quiet, backend=where,
                          keys=keys, finish=finish)


def _write_cells(configs: list[ExperimentConfig], outs: list[Path], folder: Path, group: ExperimentConfig,
                 trainer: Any, carries: Any, state: Any, boundary: Any, wall: float, compile_s: float) -> None:
    """The runner's final files of every cell (its slice of the group's runs), then the group is done."""
    import jax

    runs = configs[0].runs
    records = records_mod.concat_chunks(state.chunks)
    carries = jax.device_get(carries)  # sliced on the host: slicing device arrays would compile per slice
    for j, (cfg, cell_out) in enumerate(zip(configs, outs)):
        part = slice(j * runs, (j + 1) * runs)
        cell_out.mkdir(parents=True, exist_ok=True)
        _io.write_yaml(cell_out / "config.yaml", cfg.to_dict())
        cell_state = dataclasses.replace(state, chunks=[{k: v[part] for k, v in records.items()}])
        cell_boundary = None if boundary is None else ({k: v[part] for k, v in boundary[0].items()}, boundary[1])
        runner.finish_folder(cell_out, cfg, trainer, jax.tree.map(lambda x: x[part], carries), cell_state,
                             cell_boundary, wall, compile_s)
    _io.write_json(folder / "metadata.json", {"status": "complete", "cells": list(group.cells)})
    shutil.rmtree(folder / runner.CHECKPOINT_DIR, ignore_errors=True)
