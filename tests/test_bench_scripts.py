"""The bench scripts still run against today's API, at a tiny size (they time nothing here: the numbers
of a bench mean something only at full size, on a quiet machine; this guards against API drift, which
once broke bench/floor.py silently)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "bench"

CASES = {  # floor.py, reinforce_steps.py and small_experiment.py run through limits.py at toy sizes
    "limits": (["limits.py", "--smoke"], ["x the floor", "x full-length", "one probed run", "== summary",
                                          "floor.py: gymlab DQN run-step", "reinforce_steps.py: regrouped: whole run",
                                          "small_experiment.py: "]),
    "cli_startup": (["cli_startup.py", "--repeat", "1"], ["gymlab presets"]),
    "halving": (["halving.py", "--algo", "reinforce", "--cells", "3", "--runs", "2", "--episodes", "4", "--chunk", "2",
                 "--eta", "2", "--rungs", "2", "--confirm", "2", "--cold-only"],
                ["ratio halving / full: whole command", "env steps of the search phase", "winner: "]),
    "numerics": (["numerics.py", "--pairs", "dqn-ac", "--reps", "1", "--scale", "0.01"], ["dqn-ac ", "x"]),
    "numerics_learning": (["numerics_learning.py", "--runs", "2", "--scale", "0.005", "--only",
                           "reinforce-CartPole-v0"], ["reinforce-CartPole-v0 ", "/2"]),
    "ppo_speed": (["ppo_speed.py", "--quick", "--profile"], ["fixed iterations:", "run_episodes(", "gymlab/torch: ",
                                                            "rollout "]),
    "ray_storage": (["ray_storage.py", "--small", "1", "--large", "2", "--runs", "1", "--episodes", "2", "--chunk",
                     "1", "--warm", "0"], ["peak_rss_ratio_large_over_small", "wall_ratio_storage_over_local"]),
    "reinforce_prefix": (["reinforce_prefix.py", "--trials", "1", "--longest", "30", "--envs", "CartPole-v0"],
                         # the verdicts are the CPU's (same bits on AVX-512 Xeons, not on an AVX2 EPYC)
                         ["CartPole-v0: K=40: ", ", K=199: "]),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(CASES))
def test_bench_script_runs(name):
    args, expected = CASES[name]
    if name == "ray_storage":  # Ray runs only inside a loopback-only network namespace
        pytest.importorskip("ray")
        if subprocess.run(["unshare", "-n", "true"], capture_output=True).returncode != 0:
            pytest.skip("needs a private network namespace (unshare -n, as root)")
    proc = subprocess.run([sys.executable, str(BENCH / args[0]), *args[1:]], capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    for text in expected:
        assert text in proc.stdout, proc.stdout
