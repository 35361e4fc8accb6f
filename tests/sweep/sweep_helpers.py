"""Shared pieces of the sweep tests: tiny sweeps, the subprocess CLI of the resume tests."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

EXPERIMENTS = Path(__file__).parent.parent / "experiments"

# A tiny DQN (small nets and memory) and REINFORCE: a few episodes are enough to exercise everything.
DQN_SETS = ["batch_size=16", "memory_size=256", "hidden=16,16", "chunk_episodes=2"]
RF_SETS = ["hidden=16", "chunk_episodes=2"]


def gymlab_proc(args, mode="", env_extra=None):
    """`gymlab args` in a subprocess (tests/experiments/interrupted_cli.py; GYMLAB_TEST_MODE=mode)."""
    env = {**os.environ, "GYMLAB_TEST_MODE": mode, **(env_extra or {})}
    cmd = [sys.executable, str(EXPERIMENTS / "interrupted_cli.py"), *map(str, args)]
    return subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def sets(items):
    """--set options of `items`."""
    return [a for item in items for a in ("--set", item)]


def run_cli(args, capsys):
    """(exit status, stderr) of `gymlab args` in this process."""
    from gymlab import cli

    with pytest.raises(SystemExit) as exit_info:
        cli.main(args)
    return exit_info.value.code, capsys.readouterr().err


def assert_refused(args, says, capsys, out):
    """`gymlab args --out out` is refused: exit 2, one `error:` line containing `says`, no folder made."""
    code, err = run_cli([*args, "--out", str(out)], capsys)
    assert code == 2, err
    assert err.startswith("error: ") and err.count("\n") == 1 and says in err, err
    assert not out.exists()
