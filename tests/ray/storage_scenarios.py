"""What the `--storage` Ray tests run inside a loopback-only network namespace (ray_helpers.scenario).

    python storage_scenarios.py same ROOT      local references; on Ray with --storage ROOT/storage (2
                                               workers of 2 CPUs): two experiments, a sweep of two compile
                                               groups with confirm, a successive-halving sweep, a complete
                                               folder continued, and an
                                               experiment with one worker SIGKILLed mid-unit
    python storage_scenarios.py cluster ROOT   a two-node cluster on this machine (`ray start --head`, then
                                               `ray start --address`, 2 CPUs each): a sweep whose second
                                               node's raylet is killed mid-sweep; then the CLI driver
                                               killed with kill -9 mid-sweep and started again

Prints one JSON line (what the units reported); the test compares the folders with the local ones.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

from gymlab import _jax_setup

_jax_setup.configure(host_devices=2)  # the driver's own (local backend) layout: 2 devices, like the workers

from ray_helpers import CLI, HALVING, SMALL_DQN, STORED_SWEEP, env, stored_sweep_args, unit_progress  # noqa: E402

from gymlab.backends.local import open_backend  # noqa: E402
from gymlab.configs.experiment import parse_set, resolve_config  # noqa: E402
from gymlab.experiments.runner import run_experiment  # noqa: E402
from gymlab.sweeps.run import run_sweep  # noqa: E402

_SMALL_DQN = [tuple(s.split("=")) for s in SMALL_DQN]


def config(algo: str, runs: int, episodes: int, chunk: int, *extra: tuple[str, str]):
    overrides = [("runs", str(runs)), ("episodes", str(episodes)), ("chunk_episodes", str(chunk)), *extra]
    return resolve_config(algo, "CartPole-v0", overrides=overrides)


# a short last chunk (7 = 3 + 3 + 1) for DQN; whole vmap groups on each worker for REINFORCE. The
# experiment with a worker killed is SAME's DQN (the same programs, the same local reference).
SAME = {"dqn": config("dqn", 4, 7, 3, *_SMALL_DQN), "reinforce": config("reinforce", 20, 6, 2, ("hidden", "16"))}


def sweep_of(out: Path, backend=None, **extra) -> dict:
    algo, grid, sets, options = STORED_SWEEP
    return run_sweep(algo, "CartPole-v0", out, grid=grid, overrides=parse_set(sets), progress=False, quiet=True,
                     backend=backend, **options, **extra)


def halving_of(out: Path, backend=None) -> dict:
    algo, grid, sets, halving = HALVING
    return run_sweep(algo, "CartPole-v0", out, grid=grid, overrides=parse_set(sets), progress=False, quiet=True,
                     backend=backend, **halving)


def same(root: Path) -> dict:
    for algo, cfg in SAME.items():
        run_experiment(cfg, root / f"local-{algo}", progress=False, quiet=True)
    sweep_of(root / "local-sweep")
    halving_of(root / "local-halving")
    shorter = SAME["dqn"].replace(episodes=3)
    run_experiment(shorter, root / "continued-dqn", progress=False, quiet=True)  # complete at 3, locally
    storage = root / "storage"
    with open_backend("ray", num_cpus_per_unit=2, num_cpus=4, quiet=True, storage=str(storage)) as backend:
        for algo, cfg in SAME.items():
            run_experiment(cfg, root / f"ray-{algo}", progress=False, quiet=True, backend=backend)
        sweep_of(root / "ray-sweep", backend)
        halving_of(root / "ray-halving", backend)
        backend.unit_log[:] = []
        run_experiment(SAME["dqn"], root / "continued-dqn", progress=False, quiet=True, backend=backend)
        continued = [r["resumed_from"] for _, r in backend.unit_log if r["resumed_from"] is not None]
        backend.unit_log[:] = []
        killed = killed_mid_unit(backend, root / "ray-killed")
        log = list(backend.unit_log)
    left = sorted(str(p.relative_to(storage)) for p in storage.rglob("*"))
    return {"continued": continued, "killed": killed, "log": log, "storage_left": left}


def killed_mid_unit(backend, out: Path) -> dict:
    """SAME's DQN into `out` with the worker of the first unit to report 3 episodes SIGKILLed at once
    (inside its next chunk); which pid was killed."""
    seen: dict = {}

    def killer():
        while not any(r["done"] >= 3 for _, r in backend.unit_log):
            time.sleep(0.002)
        name, reply = next((n, r) for n, r in backend.unit_log if r["done"] >= 3)
        os.kill(reply["pid"], signal.SIGKILL)
        seen.update(unit=name, pid=reply["pid"], done=reply["done"])

    thread = threading.Thread(target=killer, daemon=True)
    thread.start()
    run_experiment(SAME["dqn"], out, progress=False, quiet=True, backend=backend)
    thread.join(timeout=5)
    return seen


def ray_cli(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    ray = Path(sys.executable).with_name("ray")
    return subprocess.run([str(ray), *args], capture_output=True, text=True, env=env(), check=check, timeout=120)


def processes() -> dict[int, str]:
    """{pid: cmdline} of every process in this network namespace: this scenario's own, not those of a
    Ray that another test runs at the same time in a namespace of its own."""
    found, here = {}, os.readlink("/proc/self/ns/net")
    for cmd in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            if os.readlink(cmd.parent / "ns" / "net") == here:
                found[int(cmd.parent.name)] = cmd.read_bytes().replace(b"\0", b" ").decode()
        except (OSError, ValueError):
            continue
    return found


def raylets() -> dict[int, str]:
    """{pid: cmdline} of every raylet process of this network namespace."""
    return {pid: line for pid, line in processes().items() if "/raylet " in line or line.startswith("raylet ")}


def stop_cluster(port: str) -> None:
    """SIGKILL this cluster's processes (GCS, raylets, agents: the ones naming its port; its workers
    exit with their raylet), not `ray stop`, which kills every Ray on the machine, other tests' too."""
    for pid, line in processes().items():
        if f":{port}" in line or f"port={port}" in line:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)


def cluster(root: Path) -> dict:
    sweep_of(root / "local-sweep")
    port = "6390"
    address = f"127.0.0.1:{port}"
    ray_cli("start", "--head", f"--port={port}", "--num-cpus=2", "--include-dashboard=false", "--disable-usage-stats")
    head = set(raylets())
    ray_cli("start", f"--address={address}", "--num-cpus=2", "--disable-usage-stats")
    second = sorted(set(raylets()) - head)
    report: dict = {"second_raylets": second, "beside_the_cluster": beside_the_cluster()}
    try:
        report.update(node_lost(root, address, second))
        report.update(driver_killed(root, address))
    finally:
        stop_cluster(port)
    return report


def beside_the_cluster() -> int:
    """CPUs of the Ray that a backend with no address opens while `ray start` has a cluster here: its own
    instance's 1, where ray.init() alone would join the cluster's 4 (and with num_cpus, fail)."""
    code = ("from gymlab.backends.local import open_backend\n"
            "with open_backend('ray', num_cpus=1, quiet=True) as b: print(int(b.ray.cluster_resources()['CPU']))")
    return int(subprocess.run([sys.executable, "-c", code], env=env(), capture_output=True, text=True,
                              check=True, timeout=300).stdout.split()[-1])


def node_lost(root: Path, address: str, second: list[int]) -> dict:
    """The sweep on both nodes (4 units of 1 CPU), the second node's raylet SIGKILLed as soon as a unit
    there has finished a chunk."""
    import ray

    seen: dict = {}
    with open_backend("ray", address, num_cpus_per_unit=1, quiet=True, storage=str(root / "storage")) as backend:
        head_node = ray.get_runtime_context().get_node_id()  # the driver is on the head's machine
        nodes = len(ray.nodes())

        def killer():
            while not any(r["node"] != head_node for _, r in backend.unit_log):
                time.sleep(0.005)
            seen["moved"] = [n for n, r in backend.unit_log if r["node"] != head_node]
            for pid in second:
                os.kill(pid, signal.SIGKILL)

        thread = threading.Thread(target=killer, daemon=True)
        thread.start()
        sweep_of(root / "node-lost", backend)
        thread.join(timeout=5)
        log = list(backend.unit_log)
    return {"head_node": head_node, "nodes": nodes, "lost": seen, "node_log": log}


def driver_killed(root: Path, address: str) -> dict:
    """`gymlab sweep --backend ray --storage` (CLI) SIGKILLed once every unit has a chunk in storage, then
    the same command again."""
    out, storage = root / "driver-killed", root / "storage-cli"
    args = [*CLI, *stored_sweep_args(), "--out", str(out), "--backend", "ray", "--address", address,
            "--storage", str(storage)]
    driver = subprocess.Popen(args, env=env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 300
    while driver.poll() is None and time.monotonic() < deadline:
        progress = unit_progress(storage)
        if len(progress) >= 2 and min(progress.values()) >= 2:
            break
        time.sleep(0.01)
    at_kill = unit_progress(storage)
    driver.kill()
    driver.wait()
    again = subprocess.run(args, env=env(), capture_output=True, text=True, timeout=600)
    return {"at_kill": at_kill, "killed_rc": driver.returncode, "again_rc": again.returncode,
            "again_err": again.stderr[-2000:]}


if __name__ == "__main__":
    name, root = sys.argv[1], Path(sys.argv[2])
    print(json.dumps({"same": same, "cluster": cluster}[name](root)), flush=True)
