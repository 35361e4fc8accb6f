"""Training a sweep's cells: one runner experiment per compile group, every cell's folder written from it.

Cells that differ only in traced (float) values share a compile group: one runner experiment in
`DIR/groups/<name>-g<i>/` whose runs are every run of every cell (`group_config`: the group's structure,
each cell's traced values in `hp`), all cells on the same run keys (common random numbers); when it ends,
each cell's slice is written as an ordinary results folder (`_write_cells`), bit for bit what
`gymlab train` with the cell's values writes.
"""

from __future__ import annotations

import dataclasses
import functools
import shutil
import threading
from pathlib import Path
from typing import Any

import numpy as np

from gymlab.backends import units
from gymlab.configs import algorithms
from gymlab.configs.experiment import ExperimentConfig, structure
from gymlab.errors import TrainingInterrupted
from gymlab.experiments import runner
from gymlab.experiments.progress import Say
from gymlab.store import files as _io
from gymlab.store import records as records_mod
from gymlab.store.sweep_folder import PHASE_DIRS
from gymlab.sweeps import spec as spec_mod


def train_cells(spec: dict[str, Any], out: Path, phase: str, cells: list[dict[str, Any]], seed: int,
                progress: bool, quiet: bool, where: Any = None, group_prefix: str | None = None) -> list[Path]:
    """`train_phase`'s training: every compile group of `cells` in DIR/groups/<group_prefix or phase>-g<i>/;
    the cells' folders."""
    base = spec_mod.spec_base(spec)
    configs = [spec_mod.cell_config(base, c["values"], seed=seed) for c in cells]
    folders = [out / PHASE_DIRS[phase] / c["name"] for c in cells]
    groups = spec_mod.group_cells(configs)
    done, jobs = 0, []
    for g, members in enumerate(groups):
        # cells already complete (a folder copied in: reproduce's study cells) are not trained again, a
        # cell's bits not depending on its group mates; a group that began training resumes as it began
        group_dir = out / "groups" / f"{group_prefix or phase}-g{g}"
        todo = [i for i in members if runner.folder_status(folders[i]) != "complete"]
        if todo and group_dir.exists():
            todo = members
        if todo:
            jobs.append((f"{phase}: cells {done + 1}-{done + len(members)} of {len(cells)}, one program "
                         f"(compile group {g + 1} of {len(groups)}; {len(todo)} to train)",
                         functools.partial(train_group, group_dir, [configs[i] for i in todo],
                                           [folders[i] for i in todo], quiet=quiet, where=where)))
        done += len(members)
    run_groups(jobs, progress, quiet, where)
    return folders


def run_groups(jobs: list[tuple[str, Any]], progress: bool, quiet: bool, where: Any) -> None:
    """Call every (title, train(progress=...)) of `jobs`: one after another, or, on a backend whose units
    share the cluster as it has room (`where.side_by_side`: Ray with --storage), all at once, each in a
    thread of its own (then without progress bars: one rich display at a time)."""
    say = Say(quiet)
    if len(jobs) < 2 or not getattr(where, "side_by_side", False):
        for title, train in jobs:
            say(title)
            train(progress=progress)
        return
    failures: list[BaseException] = []

    def train_one(title: str, train: Any) -> None:
        try:
            train(progress=False)
        except BaseException as e:  # reported by the main thread
            failures.append(e)

    say(f"{len(jobs)} compile groups side by side:")
    threads = [threading.Thread(target=train_one, args=job, daemon=True) for job in jobs]
    for (title, _), thread in zip(jobs, threads):
        say(f"  {title}")
        thread.start()
    try:
        for thread in threads:
            while thread.is_alive():
                thread.join(0.2)
    except KeyboardInterrupt:
        raise TrainingInterrupted("interrupted; every unit is saved in storage: run the same command to resume"
                                  ) from None
    if failures:
        raise failures[0]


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


def train_group(folder: Path, configs: list[ExperimentConfig], outs: list[Path], progress: bool = True,
                quiet: bool = False, where: Any = None) -> None:
    """All runs of the cells `configs` (one compile group) as one runner experiment in `folder`, on the
    backend `where` (None: this process). Every cell uses the same run keys (common random numbers)."""
    first = configs[0]
    keys = np.tile(np.asarray(algorithms.run_keys(first.seed, first.runs)), (len(configs), 1))
    finish = functools.partial(_write_cells, configs, outs)
    runner.run_experiment(group_config(configs, outs), folder, progress=progress, quiet=quiet, backend=where,
                          keys=keys, finish=finish)


def _write_cells(configs: list[ExperimentConfig], outs: list[Path], folder: Path, group: ExperimentConfig,
                 trainer: Any, source: Any, state: Any, wall: float, compile_s: float) -> None:
    """The runner's final files of every cell (its slice of the group's runs, from the RunSource `source`),
    then the group is done."""
    runs = configs[0].runs
    records = records_mod.concat_chunks(state.chunks)
    for j, (cfg, cell_out) in enumerate(zip(configs, outs)):
        part = slice(j * runs, (j + 1) * runs)
        cell_out.mkdir(parents=True, exist_ok=True)
        _io.write_yaml(cell_out / "config.yaml", cfg.to_dict())
        cell_state = dataclasses.replace(state, chunks=[{k: v[part] for k, v in records.items()}])
        runner.finish_folder(cell_out, cfg, trainer, source.sub(range(part.start, part.stop)), cell_state,
                             wall, compile_s)
    _io.write_json(folder / "metadata.json", {"status": "complete", "cells": list(group.cells), "runs": group.runs,
                                              "episodes": group.episodes, "wall_time_s": round(wall, 3),
                                              "compile_time_s": round(compile_s, 3)})
    shutil.rmtree(folder / runner.CHECKPOINT_DIR, ignore_errors=True)
