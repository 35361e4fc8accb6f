"""The bench scripts still run against today's API, at a tiny size (they time nothing here: the numbers
of a bench mean something only at full size, on a quiet machine; this guards against API drift, which
once broke bench/floor.py silently)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "bench"

CASES = {
    "floor": (["floor.py", "--runs", "2", "--steps", "20", "--reps", "1", "--envs", "CartPole-v0",
               "--only", "no records"], "x the floor"),
    "reinforce_steps": (["reinforce_steps.py", "--env", "CartPole-v0", "--runs", "5", "--episodes", "20",
                         "--chunk", "10", "--ref-episodes", "2", "--reps", "1"], "x full-length"),
    "cli_startup": (["cli_startup.py", "--repeat", "1"], "gymlab presets"),
    "reinforce_prefix": (["reinforce_prefix.py", "--trials", "1", "--longest", "30", "--envs", "CartPole-v0"],
                         "CartPole-v0: K=40: same bits"),
    "small_experiment": (["small_experiment.py", "--reps", "1", "--runs", "2", "--episodes", "4",
                          "--torch-steps", "300"], "one probed run"),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_bench_script_runs(name):
    args, expected = CASES[name]
    proc = subprocess.run([sys.executable, str(BENCH / args[0]), *args[1:]], capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert expected in proc.stdout, proc.stdout
