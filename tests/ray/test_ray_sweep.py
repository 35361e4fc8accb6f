"""`gymlab sweep --backend ray` on a real local Ray (in a loopback-only network namespace): the same bits as
the local backend, a sweep started locally and killed finished on Ray, Ctrl-C on the driver, an
unreachable cluster (workers killed mid-unit: test_ray_kills.py)."""

from __future__ import annotations

import subprocess

import pandas as pd
import pytest
from exp_helpers import assert_same_results
from ray_helpers import (
    CLI,
    SWEEPS,
    assert_same_sweep,
    env,
    episodes_saved,
    interrupted_on_ray,
    killed_locally,
    netns_command,
    read_json,
    require_netns,
    scenario,
    shared_report,
    sweep_args,
)

pytestmark = pytest.mark.slow  # a module-wide fixture trains for many seconds


@pytest.fixture(scope="module")
def sweep_root(tmp_path_factory):
    """Local sweeps, the same sweeps on Ray, and a sweep started locally (CLI), SIGKILLed after two
    chunks and finished on Ray."""

    def make(root):
        partial = root / "partial-sweep"
        held = killed_locally([*sweep_args("reinforce"), "--out", partial], partial / "groups" / "search-g0", 4,
                              GYMLAB_TEST_MODE="gated", GYMLAB_TEST_GATE=str(root / "never-opened"))
        assert held == 4, "the local sweep was not held after two chunks"
        return scenario("sweep", root)

    return shared_report(tmp_path_factory, "ray-sweep", make)


@pytest.mark.parametrize("name", ["dqn", "reinforce"])
def test_a_sweep_on_ray_equals_the_local_backend_bit_for_bit(sweep_root, name):
    root, report = sweep_root
    assert [w["devices"] for w in report["workers"]] == [2, 2]  # the local backend's layout
    sets = dict(s.split("=") for s in SWEEPS[name][2])
    runs, episodes = int(sets["runs"]), int(sets["episodes"])
    init, *chunks = report["units"][name]
    # units of whole cells over both workers: DQN 3 cells as 1 + 2, REINFORCE 2 cells as 1 + 1
    assert init == {"dqn": [[0, 2], [2, 6]], "reinforce": [[0, 10], [10, 20]]}[name]
    assert all(c == init for c in chunks) and len(chunks) == episodes // 2  # chunks of 2 episodes
    assert all((b - a) % runs == 0 for a, b in init)
    assert_same_sweep(root / f"local-sweep-{name}", root / f"ray-sweep-{name}", name)
    assert not (root / f"ray-sweep-{name}" / "groups" / "search-g0" / "checkpoint").exists()


def test_a_halving_sweep_on_ray_equals_the_local_backend_bit_for_bit(sweep_root):
    root, report = sweep_root
    local, ray = root / "local-halving", root / "ray-halving"
    groups = sorted(p.name for p in (ray / "groups").iterdir())
    assert groups == ["search-r0-g0", "search-r1-g0", "search-r2-g0"]
    # every rung's survivors went to the workers: 4 cells x 4 runs, then 2 cells, then 1 (units of whole cells)
    batch = [max(b for _, b in call) for call in report["units"]["halving"]]
    assert batch == sorted(batch, reverse=True) and set(batch) == {16, 8, 4}
    for cell in (local / "cells").iterdir():
        assert_same_results(cell, ray / "cells" / cell.name)
    pd.testing.assert_frame_equal(pd.read_parquet(local / "sweep.parquet"), pd.read_parquet(ray / "sweep.parquet"))
    assert (local / "ranking.json").read_text() == (ray / "ranking.json").read_text()


def test_a_sweep_started_locally_and_killed_finishes_on_ray_bit_identical(sweep_root):
    root, report = sweep_root
    assert report["resumed_from"] == 4
    assert len(report["resumed_units"]) == 2  # the init, then one chunk (episodes 4-5) on Ray
    assert_same_sweep(root / "local-sweep-reinforce", root / "partial-sweep", "reinforce")


def test_ctrl_c_on_a_ray_sweep_saves_the_finished_chunks_and_the_local_backend_finishes_it(tmp_path):
    """`gymlab sweep --backend ray` interrupted, then finished locally: the bits of an uninterrupted local sweep."""
    require_netns()
    out, reference = tmp_path / "interrupted", tmp_path / "reference"
    group = out / "groups" / "search-g0"
    interrupted_on_ray([*sweep_args("interrupt"), "--out", out], group, 3, out.parent / "never-opened")
    assert read_json(group / "metadata.json")["status"] == "interrupted" and 3 <= episodes_saved(group) < 9
    assert not (out / "cells").exists()
    for folder in (out, reference):
        done = subprocess.run([*CLI, *sweep_args("interrupt"), "--out", folder], env=env(), capture_output=True,
                              text=True)
        assert done.returncode == 0, done.stderr
    assert_same_sweep(reference, out, "interrupt")


def test_a_sweep_on_an_unreachable_cluster_gives_one_line_and_exit_2(tmp_path):
    require_netns()
    args = [*sweep_args("dqn"), "--backend", "ray", "--address", "127.0.0.1:9", "--out", tmp_path / "never"]
    proc = subprocess.run(netns_command([*CLI, *args]), env=env(), capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: cannot reach the Ray cluster at 127.0.0.1:9")
    assert not (tmp_path / "never").exists()
