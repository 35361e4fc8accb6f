"""`--backend ray --storage DIR` on a real Ray (in a loopback-only network namespace): work units that
advance on their own and checkpoint themselves give the local backend's bits, with a worker killed
mid-unit; the driver holds no run's state (a node lost and the driver killed: test_ray_storage_cluster.py)."""

from __future__ import annotations

import subprocess

import pandas as pd
import pytest
from exp_helpers import assert_same_results
from ray_helpers import (
    CLI,
    STORAGE_SCENARIOS,
    STORED_SWEEP,
    assert_same_stored_sweep,
    env,
    netns_command,
    require_netns,
    scenario,
    shared_report,
)

pytestmark = pytest.mark.slow  # the module-wide fixture trains for minutes


@pytest.fixture(scope="module")
def same_root(tmp_path_factory):
    return shared_report(tmp_path_factory, "ray-storage-same",
                         lambda root: scenario("same", root, script=STORAGE_SCENARIOS, timeout=900))


@pytest.mark.parametrize("algo", ["dqn", "reinforce"])
def test_units_that_checkpoint_themselves_equal_the_local_backend(same_root, algo):
    root, report = same_root
    assert_same_results(root / f"local-{algo}", root / f"ray-{algo}")
    assert not (root / f"ray-{algo}" / "checkpoint").exists()
    assert report["storage_left"] == []  # every folder's unit files are removed once it is complete


def test_a_sweep_of_two_compile_groups_side_by_side_equals_the_local_backend(same_root):
    root, _ = same_root
    assert_same_stored_sweep(root / "local-sweep", root / "ray-sweep")


def test_successive_halving_on_storage_equals_the_local_backend(same_root):
    root, _ = same_root
    assert_same_stored_sweep(root / "local-halving", root / "ray-halving")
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
    assert_same_results(root / "local-dqn", root / "ray-killed")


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
