"""`--backend ray --storage DIR` on a two-node Ray cluster on this machine (in a loopback-only network
namespace): a node lost mid-sweep and the driver killed with kill -9 give the local backend's bits, and a
backend without an address starts its own Ray beside the cluster."""

from __future__ import annotations

import pytest
from ray_helpers import STORAGE_SCENARIOS, assert_same_stored_sweep, scenario, shared_report

pytestmark = pytest.mark.slow  # the module-wide fixture trains for minutes


@pytest.fixture(scope="module")
def cluster_root(tmp_path_factory):
    return shared_report(tmp_path_factory, "ray-storage-cluster",
                         lambda root: scenario("cluster", root, script=STORAGE_SCENARIOS, timeout=1200))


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
    assert_same_stored_sweep(root / "local-sweep", root / "node-lost")


def test_a_driver_killed_with_kill_9_finishes_with_the_same_bits_when_started_again(cluster_root):
    root, report = cluster_root
    assert report["killed_rc"] == -9 and report["again_rc"] == 0, report["again_err"]
    assert min(report["at_kill"].values()) >= 2  # killed with every unit it had started holding a chunk
    assert_same_stored_sweep(root / "local-sweep", root / "driver-killed")
