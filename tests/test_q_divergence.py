"""examples/q_divergence.py: per DQN run, solved or not and the peak Q estimate against 1/(1-gamma)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from gymlab.configs import experiment as config
from gymlab.experiments import runner
from gymlab.store import results

SCRIPT = Path(__file__).resolve().parents[1] / "examples" / "q_divergence.py"


@pytest.mark.slow
def test_each_run_gets_its_peak_q_over_the_bound(tmp_path):
    exp = config.resolve_config("dqn", "CartPole-v0", overrides=[("runs", "2"), ("episodes", "6"), ("gamma", "0.9")])
    runner.run_experiment(exp, tmp_path / "dqn", progress=False, quiet=True)
    proc = subprocess.run([sys.executable, str(SCRIPT), str(tmp_path / "dqn"), "--window", "3"],
                          capture_output=True, text=True, check=True)
    assert "1/(1-gamma) = 10.0" in proc.stdout and "of the 2 unsolved" in proc.stdout
    records = results.load_records(tmp_path / "dqn")
    for run in (0, 1):
        q = records[records["run"] == run].sort_values("episode")["value_mean"].to_numpy(float)
        peak = max(q[i:i + 3].mean() for i in range(len(q) - 2))
        assert f"run {run}: not solved, peak {peak / 10:.3f}" in proc.stdout
