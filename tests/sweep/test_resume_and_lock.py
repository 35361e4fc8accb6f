"""A sweep killed with SIGKILL resumes bit-identically; one writer per folder (sweep and train alike),
the lock released when its holder dies; a folder of another spec is refused. Real CLI, subprocesses."""

from __future__ import annotations

import signal
import time

import pandas as pd
import pytest
from exp_helpers import assert_same_results
from sweep_helpers import RF_SETS, gymlab_proc, sets

from gymlab.configs.experiment import parse_set
from gymlab.sweeps import run as sweep

pytestmark = pytest.mark.slow  # a module-wide fixture trains for many seconds

GRID = ["--grid", "lr_policy=1e-3,3e-3"]
ARGS = ["sweep", "reinforce", "CartPole-v0", *GRID, "--runs", "2", "--episodes", "8", *sets(RF_SETS), "--quiet"]


def finish(proc, timeout=300):
    out, err = proc.communicate(timeout=timeout)
    return proc.returncode, out, err


def episodes_saved(folder):
    from safetensors import safe_open

    try:
        with safe_open(str(folder / "checkpoint" / "state.safetensors"), framework="numpy") as f:
            return int(f.metadata()["episodes_done"])
    except Exception:  # not written yet
        return 0


def wait_for_checkpoint(proc, folder, episodes):
    deadline = time.monotonic() + 300
    while episodes_saved(folder) < episodes:
        assert proc.poll() is None, proc.communicate()[1]
        assert time.monotonic() < deadline, "no checkpoint written"
        time.sleep(0.05)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "uninterrupted"
    sweep.run_sweep("reinforce", "CartPole-v0", out, grid={"lr_policy": ["1e-3", "3e-3"]},
                    overrides=parse_set(RF_SETS) + [("runs", "2"), ("episodes", "8")], progress=False, quiet=True)
    return out


def test_sigkill_then_rerun_equals_uninterrupted_and_second_writer_is_refused(reference, tmp_path):
    out = tmp_path / "killed"
    first = gymlab_proc([*ARGS, "--out", out], mode="gated", env_extra={"GYMLAB_TEST_GATE": str(tmp_path / "go")})
    wait_for_checkpoint(first, out / "groups" / "search-g0", 4)  # held after 2 chunks of 2 episodes
    code, _, err = finish(gymlab_proc([*ARGS, "--out", out]))  # a second writer while the first runs
    assert code == 2 and err.startswith("error: ") and "being written by another gymlab process" in err, err
    first.send_signal(signal.SIGKILL)
    assert finish(first)[0] == -signal.SIGKILL
    assert not (out / "sweep.parquet").exists()
    code, _, err = finish(gymlab_proc([*ARGS, "--out", out]))  # the dead holder's lock is gone
    assert code == 0, err
    for cell in ("lr_policy=0.001", "lr_policy=0.003"):
        assert_same_results(reference / "cells" / cell, out / "cells" / cell)
    pd.testing.assert_frame_equal(pd.read_parquet(reference / "sweep.parquet"), pd.read_parquet(out / "sweep.parquet"))
    assert (reference / "ranking.json").read_text() == (out / "ranking.json").read_text()


def test_a_folder_of_another_spec_is_refused(reference, capsys):
    from gymlab import cli

    before = sorted(p.name for p in reference.rglob("*"))
    with pytest.raises(SystemExit) as exit_info:
        cli.main(["sweep", "reinforce", "CartPole-v0", "--grid", "lr_policy=1e-3,2e-3", "--runs", "2",
                  "--episodes", "8", *sets(RF_SETS), "--quiet", "--out", str(reference)])
    assert exit_info.value.code == 2 and "holds a different sweep" in capsys.readouterr().err
    assert sorted(p.name for p in reference.rglob("*")) == before


def test_two_train_processes_on_one_folder(tmp_path):
    out = tmp_path / "train"
    args = ["train", "reinforce", "CartPole-v0", "--runs", "2", "--episodes", "8", *sets(RF_SETS), "--quiet",
            "--out", out]
    gate = tmp_path / "go"
    first = gymlab_proc(args, mode="gated", env_extra={"GYMLAB_TEST_GATE": str(gate)})
    wait_for_checkpoint(first, out, 4)
    code, _, err = finish(gymlab_proc(args))
    assert code == 2 and "being written by another gymlab process" in err, err
    gate.touch()
    code, _, err = finish(first)
    assert code == 0, err
