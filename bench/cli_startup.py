"""Start-up time of the `gymlab` command: `--help` and `presets` (target <= 0.5 s; no JAX imported).

    python bench/cli_startup.py [--repeat 7]

Each command runs in a fresh process `--repeat` times; the best (least disturbed by other load) and
median wall times and the best CPU time (user + system, less sensitive to a busy machine) are printed,
with the ratio of the best wall time to `python -c pass` measured in the same run, and whether the
process imported JAX. Most of what remains is typer itself (its parameter coercion imports pydantic).
"""

from __future__ import annotations

import argparse
import resource
import statistics
import subprocess
import sys
import time

COMMANDS = {
    "python -c pass": [sys.executable, "-c", "pass"],
    "gymlab --help": [sys.executable, "-c", "from gymlab.cli import main; main(['--help'])"],
    "gymlab presets": [sys.executable, "-c", "from gymlab.cli import main; main(['presets'])"],
}
JAX_PROBE = "import sys, atexit; atexit.register(lambda: print('JAX' if 'jax' in sys.modules else 'no JAX', file=sys.stderr)); "


def wall_times(argv: list[str], repeat: int) -> tuple[list[float], list[float]]:
    """(wall seconds, CPU seconds: user + system) of `repeat` fresh runs of `argv` (output discarded)."""
    walls, cpus = [], []
    for _ in range(repeat):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        start = time.perf_counter()
        subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
        walls.append(time.perf_counter() - start)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpus.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
    return walls, cpus


def imports_jax(argv: list[str]) -> bool:
    """Whether the command's process has JAX imported when it exits."""
    probe = [argv[0], "-c", JAX_PROBE + argv[2]]
    err = subprocess.run(probe, capture_output=True, text=True, check=True).stderr
    return err.strip().splitlines()[-1] == "JAX"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args()
    results = {name: wall_times(argv, args.repeat) for name, argv in COMMANDS.items()}
    base = min(results["python -c pass"][0])
    print(f"{'command':<16} {'best s':>7} {'median s':>9} {'best CPU s':>10} {'best / python -c pass':>22}  JAX imported")
    for name, (walls, cpus) in results.items():
        jax = "-" if name == "python -c pass" else ("yes" if imports_jax(COMMANDS[name]) else "no")
        print(f"{name:<16} {min(walls):7.3f} {statistics.median(walls):9.3f} {min(cpus):10.3f} "
              f"{min(walls) / base:22.1f}  {jax}")
    print(f"target: gymlab --help and gymlab presets <= 0.5 s ({args.repeat} runs each, {sys.executable})")


if __name__ == "__main__":
    main()
