"""Shared pieces of the sweep tests: tiny sweeps, the subprocess CLI of the resume tests."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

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
