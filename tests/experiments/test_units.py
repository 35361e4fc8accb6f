"""Splitting an experiment's runs into work units (no Ray needed)."""

from __future__ import annotations

import pytest

from gymlab.backends import local, units
from gymlab.errors import ExperimentError


@pytest.mark.parametrize("runs,workers,size", [(20, 2, 5), (20, 3, 5), (23, 4, 5), (4, 8, 1), (7, 2, 2), (1, 5, 10)])
def test_units_cover_every_run_once_in_whole_granules(runs, workers, size):
    split = units.split_runs(runs, workers, size)
    assert [i for r in split for i in r] == list(range(runs))
    assert len(split) <= workers
    assert all(len(r) % size == 0 for r in split[:-1])  # only the last unit may hold a partial granule
    assert max(len(r) for r in split) - min(len(r) for r in split) <= size  # as even as whole granules allow


def test_granules_hold_whole_vmap_groups_per_device():
    from gymlab.agents.core.batch import VMAP_GROUP

    assert units.granule("vmap", 2) == 2 * VMAP_GROUP and units.granule("map", 2) == 2


@pytest.mark.parametrize("cells,per_cell,mode,devices,workers,expected", [
    (4, 5, "map", 1, 2, [[0, 10], [10, 20]]),  # 2 whole cells per unit
    (3, 2, "map", 2, 2, [[0, 2], [2, 6]]),  # 1 + 2 cells
    (2, 10, "vmap", 2, 2, [[0, 10], [10, 20]]),  # a cell is one vmap group per device
    (2, 2, "vmap", 2, 2, [[0, 4]]),  # one granule (10 runs) holds every run: one unit
    (2, 3, "map", 1, 4, [[0, 1], [1, 3], [3, 4], [4, 6]]),  # whole cells would leave 2 units of 4 workers
])
def test_a_sweep_group_is_split_into_units_of_whole_cells_unless_that_leaves_fewer(cells, per_cell, mode, devices,
                                                                                     workers, expected):
    from gymlab.configs.experiment import resolve_config

    group = resolve_config("dqn", "CartPole-v0").replace(runs=cells * per_cell,
                                                          cells=tuple(f"c{i}" for i in range(cells)))
    split = units.unit_runs(group, mode, devices, workers)
    assert [[r.start, r.stop] for r in split] == expected
    whole_cells = all(len(r) % per_cell == 0 for r in split)
    assert whole_cells or split == units.unit_runs(group.replace(cells=()), mode, devices, workers)


def test_an_unknown_backend_or_an_address_without_ray_is_refused():
    with pytest.raises(ExperimentError, match="unknown backend 'slurm'"), local.open_backend("slurm"):
        pass
    with pytest.raises(ExperimentError, match="--address needs --backend ray"), local.open_backend("local", "h:1"):
        pass
