"""examples/compare_pooled.py pools the runs of several folders per side and tests the sides."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.stats

from gymlab.configs import experiment as config
from gymlab.experiments import runner
from gymlab.stats import core as stats
from gymlab.store import results

SCRIPT = Path(__file__).resolve().parents[1] / "examples" / "compare_pooled.py"


@pytest.mark.slow
def test_pooled_sides_are_compared_over_all_their_runs(tmp_path):
    folders = []
    for seed in (0, 1, 2):
        exp = config.resolve_config("reinforce", "CartPole-v0",
                                    overrides=[("runs", "2"), ("episodes", "3"), ("seed", str(seed))])
        runner.run_experiment(exp, tmp_path / f"s{seed}", progress=False, quiet=True)
        folders.append(tmp_path / f"s{seed}")
    proc = subprocess.run([sys.executable, str(SCRIPT), "--side", "a", *map(str, folders[:2]),
                           "--side", "b", str(folders[2])], capture_output=True, text=True, check=True)
    conv = [np.asarray(stats.summarize(results.load(f))["per_run"]["converged_length"]) for f in folders]
    pooled = np.concatenate(conv[:2])
    assert "a: 4 runs" in proc.stdout and "b: 2 runs" in proc.stdout
    p = scipy.stats.mannwhitneyu(pooled, conv[2], alternative="two-sided").pvalue
    assert f"p (converged) = {p:.3f}" in proc.stdout


def test_one_side_is_refused():
    proc = subprocess.run([sys.executable, str(SCRIPT), "--side", "a", "x"], capture_output=True, text=True)
    assert proc.returncode == 2 and "at least two" in proc.stderr
