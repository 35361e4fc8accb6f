"""The Ray driver's memory and time with work units that checkpoint themselves (`--storage`), and wall time
against the local backend on the same cores.

    python bench/ray_storage.py [--small 8] [--large 64] [--runs 5] [--episodes 20] [--chunk 5] [--warm 1]

Re-executes itself inside a private network namespace holding only loopback (`unshare -n`, as root),
starts a Ray head there (`ray start --head --num-cpus 2`) and runs each DQN sweep (study preset, one
compile group of SMALL or LARGE learning rates x RUNS runs) in a fresh driver process of its own, which
reports its peak RSS (VmHWM), and the sweep's CPU and wall time (joining the cluster is not timed):
  * `storage`: --backend ray --storage DIR, 2 units of 1 CPU per compile group;
  * `held`: --backend ray without --storage (the driver holds and checkpoints every carry), for contrast;
  * `local`: the local backend with 2 host devices.
Each timed sweep follows WARM untimed ones of the same shape (the compile cache warm for both backends;
`--warm 0` only checks that the script runs: its numbers then count compiles).
Prints the LARGE/SMALL peak-RSS ratio of each Ray mode (goal for storage: <= 1.3), the driver's CPU
seconds per chunk (over the whole sweep, and, with storage, while the units train), and storage's wall
time over local's for the LARGE sweep (goal: <= 1.15).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# bench/ holds ray.py: keep this folder off the path so `import ray` finds Ray, not that script.
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]
MARK = "GYMLAB_BENCH_IN_NETNS"
PORT = 6391


def run_driver(args: argparse.Namespace) -> None:
    """One sweep in this process; prints {wall_s, peak_rss_mb, cpu_s}."""
    from gymlab import _jax_setup

    _jax_setup.configure(host_devices=2)
    from gymlab.backends.local import open_backend
    from gymlab.sweeps.run import run_sweep

    lrs = [float(x) for x in __import__("numpy").geomspace(1e-4, 1e-2, args.cells)]
    overrides = [("runs", str(args.runs)), ("episodes", str(args.episodes)), ("chunk_episodes", str(args.chunk))]
    where = {"local": ("local", None, None), "held": ("ray", f"127.0.0.1:{PORT}", None),
             "storage": ("ray", f"127.0.0.1:{PORT}", str(Path(args.out).with_suffix(".storage")))}[args.mode]
    with open_backend(where[0], where[1], quiet=True, storage=where[2]) as backend:
        while where[1] and backend.ray.available_resources().get("CPU", 0) < 2:  # the last driver's workers
            time.sleep(0.1)  # are still being stopped: joining and waiting are start-up, not the sweep
        start, cpu = time.perf_counter(), resource.getrusage(resource.RUSAGE_SELF)
        run_sweep("dqn", "CartPole-v0", args.out, grid={"lr": lrs}, overrides=overrides, progress=False,
                  quiet=True, backend=backend, yes=True)
        wall, end = time.perf_counter() - start, resource.getrusage(resource.RUSAGE_SELF)
        scheduling = getattr(backend, "scheduling_cpu_s", None)
    peak = next(int(line.split()[1]) for line in Path("/proc/self/status").read_text().splitlines()
                if line.startswith("VmHWM:"))
    print(json.dumps({"wall_s": wall, "peak_rss_mb": peak / 1024, "scheduling_cpu_s": scheduling or 0.0,
                      "cpu_s": end.ru_utime + end.ru_stime - cpu.ru_utime - cpu.ru_stime}))


def sweep(mode: str, cells: int, args: argparse.Namespace, out: Path) -> dict:
    cmd = [sys.executable, __file__, "--driver", "--mode", mode, "--cells", str(cells), "--out", str(out),
           "--runs", str(args.runs), "--episodes", str(args.episodes), "--chunk", str(args.chunk)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit(f"error: the {mode} sweep of {cells} cells failed:\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def stop_cluster() -> None:
    """SIGKILL this bench's Ray head: the processes of its network namespace that name PORT (its workers
    exit with their raylet). Not `ray stop`, which kills every Ray on the machine, other benches' and tests'."""
    here = os.readlink("/proc/self/ns/net")
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            line = cmdline.read_bytes().replace(b"\0", b" ").decode(errors="replace")
            if os.readlink(cmdline.parent / "ns" / "net") == here and (f":{PORT}" in line or f"port={PORT}" in line):
                os.kill(int(cmdline.parent.name), signal.SIGKILL)
        except (OSError, ValueError):
            continue


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--small", type=int, default=8)
    parser.add_argument("--large", type=int, default=64)
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--chunk", type=int, default=5)
    parser.add_argument("--warm", type=int, default=1, help="untimed sweeps before each timed one")
    parser.add_argument("--driver", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--mode", help=argparse.SUPPRESS)
    parser.add_argument("--cells", type=int, help=argparse.SUPPRESS)
    parser.add_argument("--out", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.driver:
        return run_driver(args)
    if os.environ.get(MARK) != "1":  # never start Ray outside a loopback-only namespace
        cmd = ["unshare", "-n", "bash", "-c", 'ip link set lo up && exec "$@"', "netns", sys.executable, *sys.argv]
        sys.exit(subprocess.run(cmd, env={**os.environ, MARK: "1", "RAY_USAGE_STATS_ENABLED": "0"}).returncode)
    ray = str(Path(sys.executable).with_name("ray"))
    tmp = Path(tempfile.mkdtemp(prefix="gymlab-bench-ray-storage-"))
    subprocess.run([ray, "start", "--head", f"--port={PORT}", "--num-cpus=2", "--include-dashboard=false",
                    "--disable-usage-stats"], check=True, capture_output=True)
    try:
        found: dict = {}
        for mode in ("storage", "held", "local"):
            for cells in (args.small, args.large):
                for i in range(args.warm):
                    sweep(mode, cells, args, tmp / f"{mode}-{cells}-warm{i}")
                found[f"{mode}-{cells}"] = sweep(mode, cells, args, tmp / f"{mode}-{cells}")
        chunks = -(-args.episodes // args.chunk)
        report = {
            "sweeps": f"DQN CartPole-v0 study preset, {args.small} and {args.large} cells x {args.runs} runs, "
                      f"{args.episodes} episodes in chunks of {args.chunk}; 2 Ray workers of 1 CPU, or local "
                      "with 2 devices",
            "runs": {k: {m: round(v, 2) for m, v in r.items()} for k, r in found.items()},
            "peak_rss_ratio_large_over_small": {m: round(found[f"{m}-{args.large}"]["peak_rss_mb"]
                                                         / found[f"{m}-{args.small}"]["peak_rss_mb"], 3)
                                                for m in ("storage", "held")},
            "driver_cpu_s_per_chunk_whole_sweep": {k: round(r["cpu_s"] / chunks, 3) for k, r in found.items()
                                                   if not k.startswith("local")},
            "driver_cpu_s_per_chunk_while_units_train": {k: round(r["scheduling_cpu_s"] / chunks, 4)
                                                         for k, r in found.items() if k.startswith("storage")},
            "wall_ratio_storage_over_local": round(found[f"storage-{args.large}"]["wall_s"]
                                                   / found[f"local-{args.large}"]["wall_s"], 3),
        }
        print(json.dumps(report, indent=2))
    finally:
        stop_cluster()
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
