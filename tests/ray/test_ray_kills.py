"""Ray workers killed mid-unit, one by ray.kill and the other by SIGKILL of its process, both inside the
last chunk of an experiment and then of a sweep (one Ray of 2 workers of 1 CPU, in a loopback-only
network namespace): both actors are restarted, the units retried, and nothing is lost or duplicated."""

from __future__ import annotations

import pandas as pd
import pytest
from exp_helpers import assert_same_results
from ray_helpers import SWEEPS, assert_same_sweep, cell_names, scenario, shared_report

pytestmark = pytest.mark.slow  # a module-wide fixture compiles for a minute in each worker

SWEEP_EPISODES = int(dict(s.split("=") for s in SWEEPS["kill"][2])["episodes"])


@pytest.fixture(scope="module")
def killed(tmp_path_factory):
    """ROOT/experiment and ROOT/sweep (scenarios.kills), with the empty compile cache that makes the
    last chunk of each compile while the kills land."""
    return shared_report(tmp_path_factory, "ray-kills",
                         lambda root: scenario("kills", root, GYMLAB_CACHE_DIR=str(root / "empty-compile-cache"),
                                               timeout=800))


def assert_killed_inside_the_last_chunk_and_restarted(seen: dict) -> None:
    assert seen["saved"] == 3 and not seen["complete"]  # killed while the second (last) chunk was running
    assert all(a != b for a, b in zip(seen["pids"], seen["pids_after"]))  # both actors were restarted


def test_workers_killed_mid_unit_are_retried_and_nothing_is_lost_or_duplicated(killed):
    root, report = killed
    assert_killed_inside_the_last_chunk_and_restarted(report["experiment"])
    out = root / "experiment"
    records = pd.read_parquet(out / "killed" / "records.parquet")
    assert len(records) == 4 * 5 and not records.duplicated(["run", "episode"]).any()
    assert_same_results(out / "uninterrupted", out / "killed")


def test_workers_killed_mid_unit_of_a_sweep_are_retried_and_nothing_is_lost_or_duplicated(killed):
    root, report = killed
    assert_killed_inside_the_last_chunk_and_restarted(report["sweep"])
    out = root / "sweep"
    for cell in cell_names("kill"):
        records = pd.read_parquet(out / "killed" / "cells" / cell / "records.parquet")
        assert len(records) == 2 * SWEEP_EPISODES and not records.duplicated(["run", "episode"]).any()
    assert_same_sweep(out / "uninterrupted", out / "killed", "kill")
