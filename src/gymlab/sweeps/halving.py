"""Successive halving (`gymlab sweep --halving ETA --rungs N`): only the cells that earn it train on.

Rung r trains every cell still in to `spec["halving"]["episodes"][r]` episodes, scores each on what it
has so far (the sweep's metric, `stats.sweep_scores.rung_selection`) and keeps the best ceil(n / ETA);
the last rung is the full budget. Rung 0 is an ordinary search phase (`groups.train_cells`). A later rung
continues the survivors' folders: their carries at the last chunk boundary and their records go into a
new compile-group folder, `DIR/groups/search-r<r>-g<i>/`, made whole before it appears, as the
checkpoint a continued experiment starts from (store/continuation.py), so a survivor is bit for bit
`gymlab train` with its values and the larger budget, and only survivors are computed. In this process
every rung trains through one program of the last rung's runs, a block of runs at a time
(backends/local.py), so a rung boundary costs no compile, only the copy of the survivors' carries.

Every rung's scores come from each cell's records cut at that rung's budget, so the selection is the
same whether a survivor has since been continued or not: a sweep killed at any point (in a rung, between
rungs, while the cells of a rung are written) resumes with the same command and gives the same result.
"""

from __future__ import annotations

import functools
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from gymlab.backends import local
from gymlab.errors import ExperimentError
from gymlab.experiments import runner
from gymlab.experiments.progress import Say
from gymlab.stats import sweep_scores as sweep_score
from gymlab.store import continuation, results
from gymlab.store import files as _io
from gymlab.sweeps import groups
from gymlab.sweeps import spec as spec_mod


def search(spec: dict[str, Any], out: Path, higher: bool, progress: bool, quiet: bool,
           where: Any = None) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Train the search phase rung by rung; (the "search" rows: each cell scored at the last rung it
    reached, the "rungs" rows: each cell scored at every rung it reached)."""
    plan = spec["halving"]
    alive = list(spec["cells"])
    if getattr(where, "name", "local") == "local":  # this process: every rung through the last rung's program
        where = local.LocalBackend(block_runs=plan["survivors"][-1] * spec["runs"])
    rung_frames: list[pd.DataFrame] = []
    for rung, episodes in enumerate(plan["episodes"]):
        Say(quiet)(f"rung {rung + 1} of {plan['rungs']}: {len(alive)} cells to {episodes} episodes")
        rung_spec = dict(spec, episodes=episodes)
        if rung == 0:
            groups.train_cells(rung_spec, out, "search", alive, spec["seed"], progress, quiet, where,
                              group_prefix="search-r0")
        else:
            _continue_rung(rung_spec, out, rung, alive, plan["episodes"][rung - 1], progress, quiet, where)
        rung_frames.append(rung_rows(spec, out, alive, rung, episodes))
        selection = sweep_score.rung_selection(pd.concat(rung_frames, ignore_index=True), spec["cells"],
                                               higher, plan, spec_mod.rank_by(spec), cis=False)
        kept = set(selection[-1]["kept"])
        alive = [c for c in alive if c["name"] in kept]
    every = pd.concat(rung_frames, ignore_index=True)
    last = every.groupby("cell")["rung"].transform("max") == every["rung"]
    return every[last].assign(phase="search").reset_index(drop=True), every.assign(phase="rungs")


def rung_rows(spec: dict[str, Any], out: Path, cells: list[dict[str, Any]], rung: int, episodes: int
              ) -> pd.DataFrame:
    """The rows of `cells` at `rung`: each scored on its records of episodes < `episodes`."""
    frames = []
    for cell in cells:
        # records.parquet only: it is written whole, and its first `episodes` are the same before and after
        # the cell is continued (a kill while a later rung writes its cells leaves either)
        records = results.load_records(out / groups.PHASE_DIRS["search"] / cell["name"])
        cut = records[records["episode"] < episodes]
        if cut.groupby("run")["episode"].count().min() != episodes:
            raise ExperimentError(f"{out}: cell {cell['name']} holds fewer than {episodes} episodes per run; "
                                  "the sweep folder is damaged")
        frames.append(sweep_score.run_rows(cut, spec["env"], cell["name"], "search", cell["values"])
                      .assign(rung=rung, episodes=episodes))
    return pd.concat(frames, ignore_index=True)


def _continue_rung(spec: dict[str, Any], out: Path, rung: int, cells: list[dict[str, Any]], before: int,
                   progress: bool, quiet: bool, where: Any) -> None:
    """Continue `cells` (complete at `before` episodes) to spec["episodes"], one group folder per
    compile group, each started from its cells' continuation state."""
    base = spec_mod.spec_base(spec)
    configs = [spec_mod.cell_config(base, c["values"], seed=spec["seed"]) for c in cells]
    folders = [out / groups.PHASE_DIRS["search"] / c["name"] for c in cells]
    jobs = []
    for g, members in enumerate(spec_mod.group_cells(configs)):
        group_dir = out / "groups" / f"search-r{rung}-g{g}"
        if all((_episodes(folders[i]) or 0) >= spec["episodes"] for i in members):  # this rung or later
            continue
        if not group_dir.exists():
            _seed_group(group_dir, [configs[i] for i in members], [folders[i] for i in members], before)
        jobs.append((f"search: continuing {len(members)} cells (compile group {g + 1}) from episode {before}",
                     functools.partial(groups.train_group, group_dir, [configs[i] for i in members],
                                       [folders[i] for i in members], quiet=quiet, where=where)))
    groups.run_groups(jobs, progress, quiet, where)


def _episodes(folder: Path) -> int | None:
    """The budget a cell folder was completed with (None if it is not complete): metadata.json's, written
    last (config.yaml already holds the next budget while a later rung rewrites the folder)."""
    if runner.folder_status(folder) != "complete":
        return None
    return int(_io.read_json_object(folder / "metadata.json", "metadata file")["episodes"])


def _seed_group(group_dir: Path, configs: list[Any], folders: list[Path], before: int) -> None:
    """Make `group_dir` a partial runner folder of the group's experiment whose checkpoint holds its cells'
    carries and records at their last chunk boundary; built aside and renamed, so it appears whole."""
    carries, records, done = [], [], None
    for cfg, folder in zip(configs, folders):
        if _episodes(folder) != before:
            raise ExperimentError(f"{folder} is not a complete cell of {before} episodes; the sweep folder is "
                                  "damaged (remove it to start over)")
        flat, recs, at, _ = continuation.load(folder, cfg.runs)
        if done is not None and at != done:
            raise ExperimentError(f"{folder} continues from episode {at}, its group mates from {done}")
        carries.append(flat)
        records.append(recs)
        done = at
    joined = {k: np.concatenate([c[k] for c in carries]) for k in carries[0]}
    recs = {k: np.concatenate([r[k] for r in records]) for k in records[0]}
    group = groups.group_config(configs, folders)
    staging = group_dir.with_name(f".{group_dir.name}.seed")
    shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir(parents=True)
    runner.seed_folder(staging, group, joined, recs, done)
    staging.rename(group_dir)
