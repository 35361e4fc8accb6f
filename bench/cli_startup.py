"""Start-up time of the `gymlab` command: `--help` and `presets` (target <= 0.5 s; no JAX imported).

    python bench/cli_startup.py [--repeat 7] [--baseline SRC]

Each command runs in a fresh process `--repeat` times; the best (least disturbed by other load) and
median wall times and the best CPU time (user + system, less sensitive to a busy machine) are printed,
with the ratio of the best wall time to `python -c pass` measured in the same run, and whether the
process imported JAX. `--baseline SRC` also times the same commands with another gymlab source tree first
on the path (e.g. an older commit's `src/`, from `git worktree add` or `git archive`), in the same run.

What `gymlab presets` once spent its time on, and why it no longer does: typer coerces every option value
(even a default None, and `--help`'s) through a pydantic TypeAdapter, and importing pydantic alone took
0.15-0.3 s (`cli._common.plain_text_options` lets str/bool values skip it); rich's tables took another
0.1-0.2 s to import and draw (presets prints plain text). Most of what remains is typer's own import.
"""

from __future__ import annotations

import argparse
import os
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
JAX_PROBE = ("import sys, atexit; "
             "atexit.register(lambda: print('JAX' if 'jax' in sys.modules else 'no JAX', file=sys.stderr)); ")


def wall_times(argv: list[str], repeat: int, env: dict | None = None) -> tuple[list[float], list[float]]:
    """(wall seconds, CPU seconds: user + system) of `repeat` fresh runs of `argv` (output discarded)."""
    walls, cpus = [], []
    for _ in range(repeat):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        start = time.perf_counter()
        subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True, env=env)
        walls.append(time.perf_counter() - start)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpus.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
    return walls, cpus


def imports_jax(argv: list[str], env: dict | None = None) -> bool:
    """Whether the command's process has JAX imported when it exits."""
    probe = [argv[0], "-c", JAX_PROBE + argv[2]]
    err = subprocess.run(probe, capture_output=True, text=True, check=True, env=env).stderr
    return err.strip().splitlines()[-1] == "JAX"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--baseline", metavar="SRC", help="a gymlab source tree (the folder holding gymlab/) "
                        "to time as well, first on PYTHONPATH")
    args = parser.parse_args()
    envs = {"": None}
    if args.baseline:
        path = os.pathsep.join(p for p in (os.path.abspath(args.baseline), os.environ.get("PYTHONPATH")) if p)
        envs[" (baseline)"] = {**os.environ, "PYTHONPATH": path}
    rows = {}
    for name, argv in COMMANDS.items():  # this tree and the baseline one after the other, command by command
        for tag, env in envs.items():
            if name != "python -c pass" or not tag:
                rows[name + tag] = (argv, env, wall_times(argv, args.repeat, env))
    base = min(rows["python -c pass"][2][0])
    width = max(map(len, rows))
    print(f"{'command':<{width}} {'best s':>7} {'median s':>9} {'best CPU s':>10} {'best / python -c pass':>22}  "
          "JAX imported")
    for name, (argv, env, (walls, cpus)) in rows.items():
        jax = "-" if name == "python -c pass" else ("yes" if imports_jax(argv, env) else "no")
        print(f"{name:<{width}} {min(walls):7.3f} {statistics.median(walls):9.3f} {min(cpus):10.3f} "
              f"{min(walls) / base:22.1f}  {jax}")
    print(f"target: gymlab --help and gymlab presets <= 0.5 s ({args.repeat} runs each, {sys.executable})")


if __name__ == "__main__":
    main()
