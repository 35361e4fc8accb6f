"""A halving sweep SIGKILLed at any point (inside a rung, between rungs, while a rung rewrites its
cells) resumes with the same command and ends bit-identical to an uninterrupted one. Real CLI,
subprocesses killed by themselves at a chosen call (tests/experiments/interrupted_cli.py, die-at)."""

from __future__ import annotations

import signal

import pandas as pd
import pytest
from exp_helpers import assert_same_results
from sweep_helpers import RF_SETS, gymlab_proc, sets

from gymlab.configs.experiment import parse_set
from gymlab.sweeps import run as sweep

pytestmark = pytest.mark.slow  # every case trains a sweep twice in subprocesses

VALUES = ["1e-3", "2e-3", "4e-3", "8e-3", "1.6e-2"]
ARGS = ["sweep", "reinforce", "CartPole-v0", "--grid", f"lr_policy={','.join(VALUES)}", "--runs", "2",
        "--episodes", "8", "--halving", "2", "--rungs", "3", *sets(RF_SETS), "--quiet"]
RUNNER = "gymlab.experiments.runner"

# rungs of 2, 4 and 8 episodes (chunks of 2) over 5 -> 3 -> 2 cells
KILL_POINTS = {
    # finish_folder: rung 0 writes calls 1-5, rung 1 calls 6-8: the 7th leaves one cell of rung 1
    # rewritten and the next with its new config.yaml beside its old records
    "while-rung-1-writes-its-cells": f"{RUNNER}:finish_folder:7",
    # rung 0 complete, rung 1's group folder being built aside
    "between-rungs": f"{RUNNER}:seed_folder:1",
    # checkpoints: rung 0 1, rung 1 2 (its seed, episode 4), rung 2 its seed and episode 6, then 8
    "inside-the-last-rung": f"{RUNNER}:_save_checkpoint:6",
}


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("halving") / "uninterrupted"
    sweep.run_sweep("reinforce", "CartPole-v0", out, grid={"lr_policy": VALUES}, halving=2, rungs=3,
                    overrides=parse_set(RF_SETS) + [("runs", "2"), ("episodes", "8")], progress=False, quiet=True)
    return out


@pytest.mark.parametrize("point", sorted(KILL_POINTS))
def test_sigkill_anywhere_then_rerun_equals_uninterrupted(point, reference, tmp_path):
    out = tmp_path / "killed"
    killed = gymlab_proc([*ARGS, "--out", out], mode="die-at", env_extra={"GYMLAB_TEST_DIE_AT": KILL_POINTS[point]})
    _, err = killed.communicate(timeout=600)
    assert killed.returncode == -signal.SIGKILL, err
    assert not (out / "sweep.parquet").exists()
    again = gymlab_proc([*ARGS, "--out", out])
    _, err = again.communicate(timeout=600)
    assert again.returncode == 0, err
    for cell in (reference / "cells").iterdir():
        assert_same_results(cell, out / "cells" / cell.name)
    pd.testing.assert_frame_equal(pd.read_parquet(reference / "sweep.parquet"), pd.read_parquet(out / "sweep.parquet"))
    assert (reference / "ranking.json").read_text() == (out / "ranking.json").read_text()
