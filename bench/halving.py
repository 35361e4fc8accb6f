"""Successive halving against the full search it replaces: wall time, and whether it finds the same winner.

    python bench/halving.py [--algo reinforce] [--env CartPole-v0] [--cells 27] [--runs 10] [--episodes 500]
                            [--chunk 50] [--eta 3] [--rungs 3] [--confirm 3] [--seed 7] [--cold-only]

Two `gymlab sweep` commands as a user runs them (subprocesses), in one run: a random search of CELLS
cells x RUNS runs to EPISODES episodes, and the same cells (the same seed draws the same values) with
`--halving ETA --rungs N`; both with `--confirm K`, which re-runs the top K cells on the same fresh keys in
both. Each runs first with its own empty on-disk compile cache (compiles count), then again into a new
folder with that cache warm (what the next search of the same shapes costs; `--cold-only` leaves that
pass out). Prints each command's wall time, its search phase alone (the wall minus its confirm groups'
training, from the confirm cells' metadata.json), the ratios halving / full (goal: <= 0.4), and the
winner check: the same confirmed best cell, or a paired P(improvement) of one confirmed best over the
other whose 95% CI contains 0.5 (statistically indistinguishable). REINFORCE by default: a full DQN
search of 27 x 10 runs is hours on a 2-core machine.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

SPACES = {  # the spaces of docs/tuning/*.yaml, trimmed to traced values (one compile group per rung)
    "dqn": ["lr=log:2e-4:3e-3", "gamma=uniform:0.95:0.999", "tau=log:0.002:0.05", "eps_decay=uniform:0.99:0.9995",
            "eps_end=log:0.001:0.05"],
    "reinforce": ["lr_policy=log:5e-4:2e-2", "lr_value=log:5e-4:5e-2", "gamma=uniform:0.95:1.0"],
}


def sweep(args, out: Path, halving: bool, cache: Path) -> float:
    """Wall seconds of one `gymlab sweep` into `out`."""
    cmd = [sys.executable, "-c", "from gymlab import cli; cli.main()", "sweep", args.algo, args.env,
           "--random", str(args.cells), *[a for s in SPACES[args.algo] for a in ("--space", s)],
           "--runs", str(args.runs), "--episodes", str(args.episodes), "--seed", str(args.seed),
           "--confirm", str(args.confirm), "--set", f"chunk_episodes={args.chunk}", "--out", str(out),
           "--quiet", "--yes"]
    if halving:
        cmd += ["--halving", str(args.eta), "--rungs", str(args.rungs)]
    env = dict(os.environ, GYMLAB_CACHE_DIR=str(cache))
    start = time.perf_counter()
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed:\n{proc.stderr[-3000:]}")
    return wall


def confirm_seconds(out: Path) -> float:
    """Training wall time of the confirm phase's groups: each group's cells hold its wall time."""
    total = 0.0
    for group in (out / "groups").glob("confirm-g*"):
        first = json.loads((group / "metadata.json").read_text())["cells"][0]
        total += json.loads((out / "confirm" / first / "metadata.json").read_text())["wall_time_s"]
    return total


def search_steps(out: Path) -> int:
    """Environment steps the search phase's cells trained: the sum of their episodes' lengths."""
    return sum(int(pd.read_parquet(f, columns=["length"])["length"].sum())
               for f in (out / "cells").glob("*/records.parquet"))


def winner_check(full: Path, halved: Path) -> str:
    """Whether the two searches confirmed the same best cell, or a paired P(improvement) CI of one over the other."""
    from gymlab.stats import core as stats
    from gymlab.stats.sweep_scores import paired_poi_ci

    best = [json.loads((p / "ranking.json").read_text())["confirm"]["confirmed_best"] for p in (full, halved)]
    if best[0] == best[1]:
        return f"winner: the same confirmed best cell in both: {best[0]}"
    higher = json.loads((full / "ranking.json").read_text())["higher_is_better"]
    runs = []
    for folder, cell in zip((full, halved), best):
        rows = pd.read_parquet(folder / "sweep.parquet")
        mine = rows[(rows["phase"] == "confirm") & (rows["cell"] == cell)].sort_values("run")
        runs.append(mine["converged_mean"].to_numpy(float))
    poi = stats.probability_of_improvement(runs[1], runs[0], higher)
    low, high = paired_poi_ci(runs[1], runs[0], higher)
    verdict = "statistically indistinguishable" if low <= 0.5 <= high else "different"
    return (f"winner: full search {best[0]}, halving {best[1]}; P(halving's best beats full's, paired confirm runs) = "
            f"{poi:.2f} [{low:.2f}, {high:.2f}]: {verdict}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--algo", default="reinforce", choices=sorted(SPACES))
    parser.add_argument("--env", default="CartPole-v0")
    parser.add_argument("--cells", type=int, default=27)
    parser.add_argument("--runs", type=int, default=10)
    parser.add_argument("--episodes", type=int, default=500)
    parser.add_argument("--chunk", type=int, default=50)
    parser.add_argument("--eta", type=int, default=3)
    parser.add_argument("--rungs", type=int, default=3)
    parser.add_argument("--confirm", type=int, default=3)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--cold-only", action="store_true", help="leave out the warm compile cache pass")
    args = parser.parse_args()
    print(f"{args.algo} {args.env}: {args.cells} cells x {args.runs} runs x {args.episodes} episodes, "
          f"--halving {args.eta} --rungs {args.rungs}, --confirm {args.confirm}", flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        # cold: each arm's own empty compile cache, as a first run; warm: the same command into a new
        # folder with that cache filled (what a second search of the same shapes costs)
        for cache in ("cold",) if args.cold_only else ("cold", "warm"):
            folders = {arm: Path(tmp) / f"{arm}-{cache}" for arm in ("full", "halving")}
            walls = {arm: sweep(args, folders[arm], arm == "halving", Path(tmp) / f"cache-{arm}")
                     for arm in folders}
            search = {arm: walls[arm] - confirm_seconds(folders[arm]) for arm in folders}
            print(f"{cache} compile cache:")
            for arm in folders:
                print(f"  {arm:8s} wall {walls[arm]:8.1f} s   search phase {search[arm]:8.1f} s")
            print(f"  ratio halving / full: whole command {walls['halving'] / walls['full']:.3f}, "
                  f"search phase {search['halving'] / search['full']:.3f} (goal <= 0.4)", flush=True)
        # Halving's cells are prefixes of the full search's (the same bits), but later episodes are longer
        # (learnt policies balance longer): this share, not the run-episodes', is what training alone costs.
        steps = {arm: search_steps(folders[arm]) for arm in folders}
        print(f"env steps of the search phase: halving {steps['halving']}, full {steps['full']}, "
              f"ratio {steps['halving'] / steps['full']:.3f} (the wall ratio's floor before per-rung costs)")
        print(winner_check(folders["full"], folders["halving"]))


if __name__ == "__main__":
    main()
