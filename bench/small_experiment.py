"""The fixed tax of a small experiment, where it goes, and the end-to-end speed against sequential PyTorch.

    python bench/small_experiment.py [--reps 3] [--torch-steps 1500] [--variant NAME=PYTHONPATH ...]

Runs `gymlab train dqn CartPole-v0 --runs 20 --episodes 150 -q` as a user does (a fresh process, a fresh
--out folder; the first call of each variant warms the compile cache and is not counted), `--reps` times
per variant, the variants alternating so that they share the machine's load. A variant is this
interpreter with PYTHONPATH=PATH in front (e.g. `before=/tmp/base/src` for an older source tree, or a
folder holding another ml_dtypes); without any, the one variant is this environment as it is.
The training itself is timed in this process on the same compiled program (the runner's BatchedTrainer
and chunks, after a warm-up call), so tax = process wall - training = start-up, imports, tracing and
cache loading, writing (target <= 1.0 s). Then one more run per variant under bench/tax_probe.py says
where the tax goes, with the tax measured inside that run too (its wall less its own training time,
both under the same load: on a busy machine the first figure mixes two loads). \
PyTorch: the sequential port of bench/torch_dqn.py on one thread, timed over a fixed
number of steps and extrapolated to the experiment's total env steps (target >= 20x).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BENCH = Path(__file__).resolve().parent
# JAX's events that together are a program's trace, lowering and compile (or compile-cache load)
COMPILE_EVENTS = ("jaxpr_trace_duration", "jaxpr_to_mlir_module_duration", "backend_compile_duration")


def cli_args(runs: int, episodes: int) -> list[str]:
    return ["train", "dqn", "CartPole-v0", "--runs", str(runs), "--episodes", str(episodes), "-q"]


def run_env(pythonpath: str | None) -> dict[str, str]:
    env = dict(os.environ)
    if pythonpath:
        env["PYTHONPATH"] = os.pathsep.join(p for p in (pythonpath, env.get("PYTHONPATH")) if p)
    return env


def cli_wall(args: list[str], out: Path, pythonpath: str | None) -> float:
    t = time.perf_counter()
    code = "import sys; from gymlab.cli import main; sys.exit(main(sys.argv[1:]))"
    subprocess.run([sys.executable, "-c", code, *args, "--out", str(out)], check=True, env=run_env(pythonpath),
                   stderr=subprocess.DEVNULL)
    return time.perf_counter() - t


def probe(args: list[str], out: Path, pythonpath: str | None) -> dict:
    report = out.with_suffix(".json")
    subprocess.run([sys.executable, str(BENCH / "tax_probe.py"), str(report), *args, "--out", str(out)],
                   check=True, env=run_env(pythonpath), stderr=subprocess.DEVNULL)
    return json.loads(report.read_text())


def training_seconds(reps: int, runs: int, episodes: int) -> tuple[float, int]:
    """Median seconds of the runner's init + chunks of `runs` x `episodes`, in-process, warm."""
    from gymlab import _jax_setup

    _jax_setup.configure()
    import jax
    import numpy as np

    from gymlab.configs import algorithms
    from gymlab.configs import experiment as config

    exp = config.resolve_config("dqn", "CartPole-v0", overrides=[("runs", str(runs)), ("episodes", str(episodes))])
    batch = algorithms.batched(algorithms.get_algo("dqn").make_trainer(exp.agent, "CartPole-v0"))
    keys = algorithms.run_keys(exp.seed, exp.runs)
    chunk = exp.chunk_episodes
    sizes = [chunk] * (episodes // chunk) + ([episodes % chunk] if episodes % chunk else [])

    def train():
        carries = batch.init(keys)
        for n in sizes:
            carries, _ = batch.run_episodes(carries, n)
        return jax.block_until_ready(carries)

    carries = train()
    times = []
    for _ in range(reps):
        t = time.perf_counter()
        train()
        times.append(time.perf_counter() - t)
    return statistics.median(times), int(np.asarray(carries["cum_steps"]).sum())


def in_process_training(report: dict) -> float:
    """The probed run's own training: init, chunks and the waits for them, less JAX's compile events."""
    training = ("chunk ", "session.init", "device_get")
    run = sum(v for k, v in report["phases"].items() if k.startswith(training))
    return run - sum(ev.get(e, 0.0) for phase, ev in report["events_in_phase"].items() if phase.startswith(training)
                     for e in COMPILE_EVENTS)


def breakdown(report: dict) -> list[tuple[str, float]]:
    """The probed run's tax grouped: start-up, imports, JAX programs, files, config."""
    phases, programs = report["phases"], report["programs"].values()
    imports = {k.removeprefix("import "): v for k, v in phases.items() if k.startswith("import ") and v >= 0.005}
    events = lambda *names: sum(p.get(n, 0.0) for p in programs for n in names)  # noqa: E731
    files = sum(v for k, v in phases.items() if k.startswith(("checkpoint", "finish", "metadata", "results.load",
                                                                "  ")))
    return [
        ("interpreter start", report["start"]),
        ("imports: " + ", ".join(f"{k} {v:.2f}" for k, v in sorted(imports.items(), key=lambda kv: -kv[1])),
         sum(imports.values())),
        ("trace (jaxpr)", events(COMPILE_EVENTS[0])),
        ("lower (StableHLO)", events(COMPILE_EVENTS[1])),
        ("compile or load from the compile cache", events(COMPILE_EVENTS[2])),
        ("files: checkpoints, final files, metadata, summary", files),
        ("config, memory check", phases.get("resolve_config", 0.0) + phases.get("memory check", 0.0)),
    ]


def print_variant(name: str, walls: list[float], train: float, torch_total: float, report: dict) -> None:
    wall = statistics.median(walls)
    print(f"[{name}] process wall {wall:.2f} s (all: {', '.join(f'{w:.2f}' for w in walls)}); "
          f"fixed tax = wall - training: {wall - train:.2f} s (target <= 1.0); "
          f"end to end {torch_total / wall:.1f}x PyTorch (target >= 20)")
    own = in_process_training(report)
    tax = report["total"] - own
    print(f"  one probed run: {report['total']:.2f} s, of which its own training {own:.2f} s: tax {tax:.2f} s "
          f"(the same run's numbers, robust to load); heavy modules loaded: {', '.join(report.get('loaded', []))}")
    parts = breakdown(report)
    for label, seconds in parts:
        print(f"    {seconds:6.2f} s  {label}")
    rest = tax - sum(s for _, s in parts)
    print(f"    {rest:6.2f} s  the rest: CLI parsing, the runner's own Python, dispatch")


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--reps", type=int, default=3)
    p.add_argument("--torch-steps", type=int, default=1500)
    p.add_argument("--runs", type=int, default=20)
    p.add_argument("--episodes", type=int, default=150)
    p.add_argument("--variant", action="append", default=[], metavar="NAME=PYTHONPATH")
    args = p.parse_args(argv)
    variants = dict(v.split("=", 1) for v in args.variant) or {"this": None}
    cli = cli_args(args.runs, args.episodes)
    walls: dict[str, list[float]] = {name: [] for name in variants}
    with tempfile.TemporaryDirectory() as tmp:
        for name, path in variants.items():
            cli_wall(cli, Path(tmp) / f"{name}-warm", path)  # fills the compile cache
        for i in range(args.reps):
            for name, path in variants.items():
                walls[name].append(cli_wall(cli, Path(tmp) / f"{name}-{i}", path))
        probes = {name: probe(cli, Path(tmp) / f"{name}-probe", path) for name, path in variants.items()}
    train, steps = training_seconds(args.reps, args.runs, args.episodes)
    sys.path.insert(0, str(BENCH))
    import torch_dqn

    per_step = torch_dqn.seconds_per_step(args.torch_steps)
    torch_total = per_step * steps
    print(f"gymlab {' '.join(cli)} (warm compile cache), median of {args.reps}, load {os.getloadavg()[0]:.2f}:")
    print(f"  training alone (same program, in-process): {train:.2f} s for {steps} env steps")
    print(f"  PyTorch sequential port: {per_step * 1e3:.3f} ms/step (1 thread, {args.torch_steps} steps timed) "
          f"x {steps} steps = {torch_total:.1f} s extrapolated; training loop alone {torch_total / train:.1f}x")
    for name in variants:
        print_variant(name, walls[name], train, torch_total, probes[name])


if __name__ == "__main__":
    main(sys.argv[1:])
