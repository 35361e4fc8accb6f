"""The Ray backend against the local one, on this machine, and what 1-device workers change.

    python bench/ray.py [--case train|sweep] [--algo dqn] [--runs 20] [--cells 4] [--episodes 60]
                        [--chunk 20] [--preset study] [--reps 3]

Re-executes itself inside a private network namespace holding only loopback (`unshare -n`, as root),
so Ray binds 127.0.0.1 and nothing leaves the machine. In one process: the case on the local backend
(2 host devices) and on a local Ray with 2 single-CPU workers, first once each to compile, then REPS
times each, interleaved; the best of each is compared (the driver's loading of programs from the on-disk
compile cache is taken out of both). Ray start-up (instance + actors) and the first runs are reported apart.
Cases: `train`, one experiment of RUNS runs (one unit of RUNS/2 runs per worker); `sweep`, a grid of
CELLS learning rates x RUNS runs per cell (one compile group; units of whole cells).
Prints the wall-time ratio Ray / local, the per-unit cost, and how the 1-device workers' results
differ from the local 2-device run's (records and parameters).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# This file is named ray.py: keep its folder off the path so `import ray` finds Ray, not this script.
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]
MARK = "GYMLAB_BENCH_IN_NETNS"


def reexec_in_netns() -> None:
    """Run this script again inside a loopback-only network namespace (never Ray outside one)."""
    cmd = ["unshare", "-n", "bash", "-c", 'ip link set lo up && exec "$@"', "netns", sys.executable, *sys.argv]
    sys.exit(subprocess.run(cmd, env={**os.environ, MARK: "1"}).returncode)


def only_loopback() -> bool:
    links = subprocess.run(["ip", "-o", "link"], capture_output=True, text=True).stdout.splitlines()
    return [line.split(":")[1].strip() for line in links] == ["lo"]


def differences(a: Path, b: Path) -> dict:
    """How two results folders of one experiment differ: records and parameters."""
    import numpy as np

    from gymlab.store import results

    ra, rb = results.load(a), results.load(b)
    cols = [c for c in ra.records.columns if c not in ("run", "episode")]
    differ = {c: int((~_same(ra.records[c].to_numpy(), rb.records[c].to_numpy())).sum()) for c in cols}
    param_diff, first = 0.0, None
    for run in range(ra.config["runs"]):
        pa, pb = results.load_params_flat(a, run), results.load_params_flat(b, run)
        param_diff = max(param_diff, max(float(np.max(np.abs(pa[k] - pb[k]))) for k in pa))
        lengths = (ra.records.query("run == @run")["length"].to_numpy()
                   != rb.records.query("run == @run")["length"].to_numpy())
        if lengths.any():
            first = min(first if first is not None else 10**9, int(np.argmax(lengths)))
    return {"records_differing": differ, "max_abs_param_diff": param_diff,
            "first_episode_with_other_length": first,
            "converged_mean": [ra.summary["converged"]["mean"], rb.summary["converged"]["mean"]]}


def _same(a, b):
    """Elementwise equality with NaN equal to NaN (an episode without updates has a NaN loss)."""
    import numpy as np

    return (a == b) | (np.isnan(a) & np.isnan(b)) if a.dtype.kind == "f" else a == b


LRS = ["1e-4", "3e-4", "1e-3", "3e-3", "2e-4", "5e-4", "2e-3", "5e-3"]


def make_case(args):
    """(what it is, train(out, backend=None), the results folders of an out)."""
    from gymlab.configs.experiment import resolve_config
    from gymlab.experiments.runner import run_experiment
    from gymlab.sweeps.run import run_sweep

    overrides = [("runs", str(args.runs)), ("episodes", str(args.episodes)), ("chunk_episodes", str(args.chunk))]
    what = (f"{args.algo} {args.env} ({args.preset}), {args.runs} runs x {args.episodes} episodes, "
            f"chunks of {args.chunk}")
    if args.case == "train":
        cfg = resolve_config(args.algo, args.env, preset=args.preset, overrides=overrides)
        return what, lambda out, backend=None: run_experiment(cfg, out, progress=False, quiet=True,
                                                               backend=backend), lambda out: [out]
    key = "lr" if args.algo == "dqn" else "lr_policy,lr_value"
    grid = {key: LRS[:args.cells]}

    def train(out, backend=None):
        run_sweep(args.algo, args.env, out, grid=grid, preset=args.preset, overrides=overrides, progress=False,
                  quiet=True, backend=backend)
    return f"sweep of {args.cells} cells ({key}), each {what}", train, lambda out: sorted((out / "cells").iterdir())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case", choices=("train", "sweep"), default="train")
    parser.add_argument("--algo", default="dqn")
    parser.add_argument("--env", default="CartPole-v0")
    parser.add_argument("--preset", default="study")
    parser.add_argument("--runs", type=int, default=None, help="runs (per cell); default 20 (train), 5 (sweep)")
    parser.add_argument("--cells", type=int, default=4, help="sweep: learning rates in the grid (at most 8)")
    parser.add_argument("--episodes", type=int, default=60)
    parser.add_argument("--chunk", type=int, default=20)
    parser.add_argument("--reps", type=int, default=3, help="timed runs of each backend, after a first one")
    args = parser.parse_args()
    args.runs = args.runs or (20 if args.case == "train" else 5)
    if os.environ.get(MARK) != "1":
        reexec_in_netns()
    if not only_loopback():
        sys.exit("error: not in a loopback-only network namespace; refusing to start Ray")

    from gymlab import _jax_setup

    _jax_setup.configure(host_devices=2)
    from gymlab.backends.local import open_backend
    from gymlab.store import results

    what, train, folders = make_case(args)
    tmp = Path(tempfile.mkdtemp(prefix="gymlab-bench-ray-"))
    try:
        timings: dict[str, list[float]] = {"local": [], "ray": []}

        def timed(name: str, backend=None) -> float:  # wall time without the driver's compiling or loading
            start = time.perf_counter()  # programs from the compile cache (a worker keeps its programs)
            train(tmp / name, backend)
            wall = time.perf_counter() - start
            return wall - json.loads((folders(tmp / name)[0] / "metadata.json").read_text())["compile_time_s"]

        start = time.perf_counter()
        with open_backend("ray", num_cpus_per_unit=1, num_cpus=2, quiet=True) as backend:
            backend._start_actors(2)
            timings["ray_startup_s"] = time.perf_counter() - start
            units, run_units = [], backend.run_units

            def logged(exp_config, work, n, keys=None):  # the run slices that went to the workers
                units[:] = [len(r) for r, _ in work]
                return run_units(exp_config, work, n, keys=keys)

            backend.run_units = logged

            timings["local_first_s"], timings["ray_first_s"] = timed("local-0"), timed("ray-0", backend)
            for rep in range(1, args.reps + 1):  # interleaved, so other load hits both alike
                timings["local"].append(timed(f"local-{rep}"))
                timings["ray"].append(timed(f"ray-{rep}", backend))
        local, ray_wall = min(timings["local"]), min(timings["ray"])
        steps = sum(int(results.load(f).records["length"].sum()) for f in folders(tmp / "ray-1"))
        pairs = zip(folders(tmp / "local-1"), folders(tmp / "ray-1"))
        report = {
            "case": args.case,
            "experiment": what,
            "timings_s": {k: [round(x, 3) for x in v] if isinstance(v, list) else round(v, 3)
                          for k, v in timings.items()},
            "ratio_ray_over_local": round(ray_wall / local, 3),
            "units": units,
            "run_steps": steps,
            "unit_cost_us_per_run_step": round(1e6 * ray_wall / (steps / len(units)), 2),
            "one_device_workers_vs_local_two_devices": {a.name: differences(a, b) for a, b in pairs},
        }
        print(json.dumps(report, indent=2))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
