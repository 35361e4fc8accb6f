"""A sweep against separate experiments: compiles, cost per run-step, and wall time against `gymlab train`.

    python bench/sweep.py [--episodes 30] [--runs 20] [--skip-cli]

1. In this process (compile cache off): the 8-learning-rate sweep of DQN (study preset, CartPole-v0,
   RUNS runs per cell) through `run_sweep`, and one RUNS-run experiment through `run_experiment`. Prints
   the XLA compiles of each (the sweep should compile what one experiment compiles: once) and the
   seconds per run-step without compile time (env steps summed over all runs), and their ratio
   (target <= 1.1).
2. As a user runs them (subprocesses, a fresh on-disk compile cache per side): 8 `gymlab train` commands,
   one per learning rate, against one `gymlab sweep`; the ratio of wall times, start-up and compile included.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ["GYMLAB_NO_COMPILE_CACHE"] = "1"  # part 1 counts and times real compiles

from gymlab import _jax_setup  # noqa: E402

_jax_setup.configure()

import jax  # noqa: E402
import jax.monitoring  # noqa: E402

from gymlab.configs.experiment import resolve_config  # noqa: E402
from gymlab.experiments import runner
from gymlab.store import results
from gymlab.store.metadata import CompileClock  # noqa: E402
from gymlab.sweeps import run as sweep  # noqa: E402

LRS = ["1e-4", "2e-4", "3e-4", "5e-4", "8e-4", "1e-3", "2e-3", "5e-3"]
COMPILES = []
jax.monitoring.register_event_duration_secs_listener(
    lambda event, duration, **_: (
        COMPILES.append(event) if event == "/jax/core/compile/backend_compile_duration" else None))


def timed(fn) -> tuple[float, float, int]:
    """(seconds without compiling, compile seconds, XLA compiles) of fn()."""
    c0, n0, t0 = CompileClock.seconds(), len(COMPILES), time.perf_counter()
    fn()
    wall, compile_s = time.perf_counter() - t0, CompileClock.seconds() - c0
    return wall - compile_s, compile_s, len(COMPILES) - n0


def run_steps(folder: Path) -> int:
    """Environment steps over all runs of a results folder."""
    return int(results.load(folder).records["length"].sum())


def training_seconds(folder: Path) -> float:
    """The runner's training time of a results folder (wall minus compile; a cell gives its group's)."""
    meta = results.load(folder).metadata
    return meta["wall_time_s"] - meta["compile_time_s"]


def in_process(tmp: Path, runs: int, episodes: int) -> None:
    sets = [("runs", str(runs)), ("episodes", str(episodes)), ("chunk_episodes", str(episodes))]
    cfg = resolve_config("dqn", "CartPole-v0", overrides=sets)
    one_s, one_c, one_n = timed(lambda: runner.run_experiment(cfg, tmp / "one", progress=False, quiet=True))
    sw_s, sw_c, sw_n = timed(lambda: sweep.run_sweep("dqn", "CartPole-v0", tmp / "sweep", grid={"lr": LRS},
                                                     overrides=sets, progress=False, quiet=True))
    one_steps = run_steps(tmp / "one")
    sw_steps = sum(run_steps(p) for p in (tmp / "sweep" / "cells").iterdir())
    per_one, per_sw = one_s / one_steps, sw_s / sw_steps
    # The training loop alone (the runner's wall minus compile, before the final files and scores).
    loop_one, loop_sw = training_seconds(tmp / "one"), training_seconds(next((tmp / "sweep" / "cells").iterdir()))
    print(f"DQN study CartPole-v0, {runs} runs x {episodes} episodes, {len(jax.devices())} devices")
    print(f"one experiment ({runs} runs): {one_n} XLA compiles ({one_c:.1f} s), {one_s:.2f} s for {one_steps} "
          f"run-steps = {per_one * 1e6:.1f} us/run-step")
    print(f"sweep ({len(LRS)} lr x {runs} runs): {sw_n} XLA compiles ({sw_c:.1f} s), {sw_s:.2f} s for {sw_steps} "
          f"run-steps = {per_sw * 1e6:.1f} us/run-step")
    print(f"training loop only: experiment {loop_one / one_steps * 1e6:.1f}, sweep {loop_sw / sw_steps * 1e6:.1f} "
          f"us/run-step")
    print(f"sweep / experiment per run-step: {(loop_sw / sw_steps) / (loop_one / one_steps):.3f} training loop "
          f"(target <= 1.1), {per_sw / per_one:.3f} end to end (cell folders and scores included); "
          f"compiled once, not per cell: {'yes' if sw_n <= one_n else 'NO'} (the experiment, run first, also "
          f"compiles the small shared programs)")


def as_commands(tmp: Path, runs: int, episodes: int) -> None:
    common = ["--runs", str(runs), "--episodes", str(episodes), "--quiet"]

    def gymlab(args, cache):
        env = {**os.environ, "GYMLAB_CACHE_DIR": str(cache)}
        env.pop("GYMLAB_NO_COMPILE_CACHE")
        subprocess.run([sys.executable, "-c", "from gymlab.cli import main; main()", *args], check=True, env=env,
                       stdout=subprocess.DEVNULL)

    t0 = time.perf_counter()
    for i, lr in enumerate(LRS):
        gymlab(["train", "dqn", "CartPole-v0", "--set", f"lr={lr}", *common, "--out", str(tmp / f"t{i}")], tmp / "c1")
    trains = time.perf_counter() - t0
    t0 = time.perf_counter()
    gymlab(["sweep", "dqn", "CartPole-v0", "--grid", "lr=" + ",".join(LRS), *common, "--out", str(tmp / "s")],
           tmp / "c2")
    swept = time.perf_counter() - t0
    print(f"{len(LRS)} x `gymlab train`: {trains:.1f} s wall; one `gymlab sweep`: {swept:.1f} s wall; "
          f"ratio {trains / swept:.2f}x (start-up and compile included, fresh compile cache each)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--episodes", type=int, default=30)
    ap.add_argument("--skip-cli", action="store_true", help="Only part 1.")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        in_process(Path(tmp), args.runs, args.episodes)
        if not args.skip_cli:
            as_commands(Path(tmp), args.runs, args.episodes)


if __name__ == "__main__":
    main()
