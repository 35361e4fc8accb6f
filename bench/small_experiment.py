"""The fixed tax of a small experiment, and its end-to-end speed against sequential PyTorch.

    python bench/small_experiment.py [--reps 3] [--torch-steps 1500]

Runs `gymlab train dqn CartPole-v0 --runs 20 --episodes 150` as a user does (a fresh process, a fresh
--out folder; the first call warms the compile cache and is not counted), `--reps` times. The training
itself is timed in this process on the same compiled program (the same BatchedTrainer and chunks as
the runner, after a warm-up call), so tax = process wall - training = start-up, cache loading and
writing (target <= 1.0 s). PyTorch: the sequential port of bench/torch_dqn.py on one thread, timed
over a fixed number of steps and extrapolated to the experiment's total env steps (target >= 20x).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ARGS = ["train", "dqn", "CartPole-v0", "--runs", "20", "--episodes", "150", "-q"]


def cli_wall(out: Path) -> float:
    t = time.perf_counter()
    subprocess.run([str(Path(sys.executable).parent / "gymlab"), *ARGS, "--out", str(out)], check=True)
    return time.perf_counter() - t


def training_seconds(reps: int) -> tuple[float, int]:
    """Median seconds of the runner's chunks (50 episodes each) of 20 runs x 150 episodes, in-process."""
    from gymlab import _jax_setup

    _jax_setup.configure()
    import jax
    import numpy as np

    from gymlab.experiments import backend, config

    exp = config.resolve_config("dqn", "CartPole-v0", overrides=[("runs", "20"), ("episodes", "150")])
    batch = backend.batched(backend.get_algo("dqn").make_trainer(config.agent_config(exp), "CartPole-v0"))
    keys = backend.run_keys(exp["seed"], exp["runs"])

    def train():
        carries = batch.init(keys)
        for _ in range(150 // exp["chunk_episodes"]):
            carries, _ = batch.run_episodes(carries, exp["chunk_episodes"])
        return jax.block_until_ready(carries)

    carries = train()
    times = []
    for _ in range(reps):
        t = time.perf_counter()
        train()
        times.append(time.perf_counter() - t)
    return statistics.median(times), int(np.asarray(carries["cum_steps"]).sum())


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--reps", type=int, default=3)
    p.add_argument("--torch-steps", type=int, default=1500)
    args = p.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        cli_wall(Path(tmp) / "warm")  # fills the compile cache
        walls = [cli_wall(Path(tmp) / f"r{i}") for i in range(args.reps)]
        meta = json.loads((Path(tmp) / "r0" / "metadata.json").read_text())
    train, steps = training_seconds(args.reps)
    sys.path.insert(0, str(Path(__file__).parent))
    import torch_dqn

    per_step = torch_dqn.seconds_per_step(args.torch_steps)
    wall = statistics.median(walls)
    torch_total = per_step * steps
    print(f"gymlab {' '.join(ARGS)} (warm compile cache), median of {args.reps}:")
    print(f"  process wall {wall:.2f} s (all: {', '.join(f'{w:.2f}' for w in walls)}); metadata wall_time_s "
          f"{meta['wall_time_s']}, compile_time_s {meta['compile_time_s']}")
    print(f"  training alone (same program, in-process): {train:.2f} s for {steps} env steps")
    print(f"  fixed tax = wall - training: {wall - train:.2f} s (target <= 1.0)")
    print(f"  PyTorch sequential port: {per_step * 1e3:.3f} ms/step (1 thread, {args.torch_steps} steps timed) "
          f"x {steps} steps = {torch_total:.1f} s extrapolated")
    print(f"  end to end: {torch_total / wall:.1f}x PyTorch (target >= 20); training loop alone "
          f"{torch_total / train:.1f}x")


if __name__ == "__main__":
    main(sys.argv[1:])
