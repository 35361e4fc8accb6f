"""Issue 13's ratios in one run: the DQN run-step against its floor, REINFORCE per actual step, the tax.

    python bench/limits.py [--smoke]

Runs bench/floor.py, bench/reinforce_steps.py and bench/small_experiment.py one after another (each
measures its own reference in the same run), prints their outputs, then the headline line of each
(targets: DQN <= 1.1x the floor, REINFORCE <= 1.25x full-length, tax <= 1.0 s and >= 20x PyTorch).
`--smoke` runs them at toy sizes, to check that they work (its numbers mean nothing).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parent

FULL = {
    "floor.py": ["--reps", "3"],
    "reinforce_steps.py": [],
    "small_experiment.py": [],
}
SMOKE = {
    "floor.py": ["--runs", "2", "--steps", "20", "--reps", "1", "--envs", "CartPole-v0", "--only", "no records"],
    "reinforce_steps.py": ["--env", "CartPole-v0", "--runs", "5", "--episodes", "20", "--chunk", "10",
                           "--ref-episodes", "2", "--reps", "1"],
    "small_experiment.py": ["--reps", "1", "--runs", "2", "--episodes", "4", "--torch-steps", "300"],
}
HEADLINES = {  # the lines of each script's output that hold its ratio
    "floor.py": "gymlab DQN run-step",
    "reinforce_steps.py": "whole run",
    "small_experiment.py": "fixed tax",
}


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--smoke", action="store_true", help="toy sizes: check the scripts run")
    args = p.parse_args(argv)
    headlines = []
    for script, script_args in (SMOKE if args.smoke else FULL).items():
        print(f"== python bench/{script} {' '.join(script_args)}", flush=True)
        out = subprocess.run([sys.executable, str(BENCH / script), *script_args], check=True,
                             capture_output=True, text=True).stdout
        print(out, flush=True)
        headlines += [f"{script}: {line.strip()}" for line in out.splitlines() if HEADLINES[script] in line]
    print("== summary")
    print("\n".join(headlines))


if __name__ == "__main__":
    main(sys.argv[1:])
