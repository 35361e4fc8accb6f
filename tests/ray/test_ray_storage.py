"""`--backend ray --storage DIR` on a real Ray (in a loopback-only network namespace): work units that
advance on their own and checkpoint themselves give the local backend's bits, with a worker killed
mid-unit, a node lost mid-sweep and the driver killed with kill -9; the driver holds no run's state."""

from __future__ import annotations

import subprocess

import pandas as pd
import pytest
from exp_helpers import assert_same_results
from ray_helpers import (
    CLI,
    STORAGE_SCENARIOS,
    STORED_SWEEP,
    env,
    netns_command,
    require_netns,
    scenario,
    shared_report,
)

pytestmark = pytest.mark.slow  # the module-wide fixtures train for minutes


def cells(out):
    return sorted(p.name for p in (out / "cells").iterdir())


def assert_same_sweep(a, b) -> None:
    """Two sweep folders hold the same bits: every search and confirm cell, sweep.parquet, ranking.json."""
    assert cells(a) == cells(b) and len(cells(a)) == 4
    for phase in ("cells", "confirm"):
        for cell in sorted(p.name for p in (a / phase).iterdir()) if (a / phase).exists() else []:
            assert_same_results(a / phase / cell, b / phase / cell)
    pd.testing.assert_frame_equal(pd.read_parquet(a / "sweep.parquet"), pd.read_parquet(b / "sweep.parquet"))
    assert (a / "ranking.json").read_text() == (b / "ranking.json").read_text()


@pytest.fixture(scope="module")
def same_root(tmp_path_factory):
    return shared_report(tmp_path_factory, "ray-storage-same",
                         lambda root: scenario("same", root, script=STORAGE_SCENARIOS, timeout=900))


@pytest.fixture(scope="module")
def cluster_root(tmp_path_factory):
    return shared_report(tmp_path_factory, "ray-storage-cluster",
                         lambda root: scenario("cluster", root, script=STORAGE_SCENARIOS, timeout=1200))


@pytest.mark.parametrize("algo", ["dqn", "reinforce"])
def test_units_that_checkpoint_themselves_equal_the_local_backend(same_root, algo):
    root, report = same_root
    assert_same_results(root / f"local-{algo}", root / f"ray-{algo}")
    assert not (root / f"ray-{algo}" / "checkpoint").exists()
    assert report["storage_left"] == []  # every folder's unit files are removed once it is complete


def test_a_sweep_of_two_compile_groups_side_by_side_equals_the_local_backend(same_root):
    root, _ = same_root
    assert_same_sweep(root / "local-sweep", root / "ray-sweep")


def test_successive_halving_on_storage_equals_the_local_backend(same_root):
    root, _ = same_root
    assert_same_sweep(root / "local-halving", root / "ray-halving")
    rows = pd.read_parquet(root / "ray-halving" / "sweep.parquet")
    assert sorted(rows.query("phase == 'rungs'")["rung"].unique()) == [0, 1, 2]


def test_a_complete_local_folder_continued_on_storage_starts_the_units_from_its_state(same_root):
    root, report = same_root
    assert report["continued"] == [3, 3]  # both units took up the folder's state at episode 3
    assert_same_results(root / "local-dqn", root / "continued-dqn")


def test_a_worker_killed_mid_unit_resumes_that_unit_from_its_file_and_the_others_go_on(same_root):
    root, report = same_root
    killed, log = report["killed"], report["log"]
    unit = killed["unit"]
    after = [r for name, r in log if name == unit and r["pid"] != killed["pid"]]
    assert after and after[0]["resumed_from"] == killed["done"] == 3  # at most one chunk of it was lost
    # the other unit did not wait for it: it went on past episode 3 before the killed unit came back
    first_back = next(i for i, (name, r) in enumerate(log) if name == unit and r["pid"] != killed["pid"])
    assert any(name != unit and r["done"] > 3 for name, r in log[:first_back])
    assert_same_results(root / "local-killed", root / "ray-killed")


def test_a_backend_without_an_address_starts_its_own_ray_beside_a_started_cluster(cluster_root):
    assert cluster_root[1]["beside_the_cluster"] == 1  # its own 1 CPU, not the two nodes' 4


def test_losing_a_node_moves_its_units_to_the_head_which_resumes_them(cluster_root):
    root, report = cluster_root
    assert report["nodes"] == 2 and report["second_raylets"]
    head, log = report["head_node"], report["node_log"]
    moved = set(report["lost"]["moved"])
    assert moved
    for unit in moved:
        replies = [r for name, r in log if name == unit]
        back = [r for r in replies if r["node"] == head]
        assert back and back[0]["resumed_from"], f"{unit} did not resume from its file on the head"
    assert_same_sweep(root / "local-sweep", root / "node-lost")


def test_a_driver_killed_with_kill_9_finishes_with_the_same_bits_when_started_again(cluster_root):
    root, report = cluster_root
    assert report["killed_rc"] == -9 and report["again_rc"] == 0, report["again_err"]
    assert min(report["at_kill"].values()) >= 2  # killed with every unit it had started holding a chunk
    assert_same_sweep(root / "local-sweep", root / "driver-killed")


def test_storage_without_ray_and_a_bad_uri_give_one_line_and_exit_2(tmp_path):
    require_netns()
    algo, grid, sets, _ = STORED_SWEEP
    train = ["train", algo, "CartPole-v0", "--set", "episodes=2", "--quiet"]
    local = subprocess.run([*CLI, *train, "--out", tmp_path / "a", "--storage", tmp_path / "s"], env=env(),
                           capture_output=True, text=True)
    assert local.returncode == 2 and local.stderr.strip().splitlines() == ["error: --storage needs --backend ray"]
    bad = subprocess.run(netns_command([*CLI, *train, "--out", tmp_path / "b", "--backend", "ray",
                                        "--storage", "nosuch://x"]), env=env(), capture_output=True, text=True)
    lines = bad.stderr.strip().splitlines()
    assert bad.returncode == 2 and len(lines) == 1 and lines[0].startswith("error: --storage 'nosuch://x' cannot")
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()
