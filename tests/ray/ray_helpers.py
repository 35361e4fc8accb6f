"""Processes in a loopback-only network namespace (`unshare -n`, then `ip link set lo up`), and the
process tree a test must see gone after gymlab exits."""

from __future__ import annotations

import contextlib
import fcntl
import functools
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

HERE = Path(__file__).parent
SCENARIOS = HERE / "scenarios.py"
STORAGE_SCENARIOS = HERE / "storage_scenarios.py"
# The CLI through interrupted_cli.py, so GYMLAB_TEST_MODE=gated can hold it after two chunks.
CLI = [sys.executable, str(HERE.parent / "experiments" / "interrupted_cli.py")]
TWO_DEVICES = "--xla_force_host_platform_device_count=2"
# A DQN small enough that a few episodes train it (small nets and memory: updates from the 16th step).
SMALL_DQN = ["batch_size=16", "memory_size=256", "hidden=16,16"]
# The sweeps of the Ray sweep tests: (algo, grid, --set values). DQN: 3 cells of 2 runs (units of 1 and
# 2 cells on 2 workers); REINFORCE: 2 cells of 10 runs (one whole vmap group per device each).
_DQN = [*SMALL_DQN, "runs=2"]
SWEEPS = {
    "dqn": ("dqn", {"lr": ["1e-3", "3e-4", "1e-4"]}, [*_DQN, "episodes=4", "chunk_episodes=2"]),
    "reinforce": ("reinforce", {"lr_policy": ["1e-3", "4e-3"]}, ["hidden=16", "runs=10", "episodes=6",
                                                                  "chunk_episodes=2"]),
    "kill": ("dqn", {"lr": ["1e-3", "3e-4"]}, [*_DQN, "episodes=4", "chunk_episodes=3"]),
    "interrupt": ("dqn", {"lr": ["1e-3", "3e-4"]}, [*_DQN, "episodes=9", "chunk_episodes=3"]),
}


# A successive-halving sweep (4 cells, ETA 2, rungs of 2, 4 and 8 episodes) for the Ray sweep scenario.
HALVING = ("reinforce", {"lr_policy": ["1e-3", "2e-3", "4e-3", "8e-3"]},
           ["hidden=16", "runs=4", "episodes=8", "chunk_episodes=2"], {"halving": 2, "rungs": 3})


# The sweep of the --storage tests: two compile groups (hidden sizes) of 2 cells x 2 runs, then confirm.
STORED_SWEEP = ("dqn", {"hidden": ["16x16", "32"], "lr": ["1e-3", "3e-4"]},
                ["batch_size=16", "memory_size=256", "runs=2", "episodes=8", "chunk_episodes=2"], {"confirm": 1})


def stored_sweep_args() -> list[str]:
    """`gymlab sweep` arguments of STORED_SWEEP (quiet)."""
    algo, grid, sets, options = STORED_SWEEP
    grids = [a for k, v in grid.items() for a in ("--grid", f"{k}={','.join(v)}")]
    extra = [a for k, v in options.items() for a in (f"--{k}", str(v))]
    return ["sweep", algo, "CartPole-v0", *grids, *[a for s in sets for a in ("--set", s)], *extra, "--quiet"]


def unit_progress(storage: Path) -> dict[str, int]:
    """{unit file: episodes it holds} of every unit file under `storage` (--storage's directory)."""
    from safetensors import safe_open

    found = {}
    for path in Path(storage).rglob("runs-*.safetensors"):
        try:
            with safe_open(str(path), framework="numpy") as f:
                found[str(path.relative_to(storage))] = int(f.metadata()["episodes_done"])
        except Exception:  # being replaced, or removed once its folder is complete
            continue
    return found


def cell_names(name: str) -> list[str]:
    """The cell folders of SWEEPS[name] (a grid of one key)."""
    (key, values), = SWEEPS[name][1].items()
    return [f"{key}={float(v):.6g}" for v in values]


def assert_same_sweep(a: Path, b: Path, name: str) -> None:
    """Two sweep folders of SWEEPS[name] hold the same bits: every cell, sweep.parquet, ranking.json."""
    import pandas as pd
    from exp_helpers import assert_same_results  # tests/experiments: on the tests' path, not the scenarios'

    for cell in cell_names(name):
        assert_same_results(a / "cells" / cell, b / "cells" / cell)
    pd.testing.assert_frame_equal(pd.read_parquet(a / "sweep.parquet"), pd.read_parquet(b / "sweep.parquet"))
    assert (a / "ranking.json").read_text() == (b / "ranking.json").read_text()


def assert_same_stored_sweep(a: Path, b: Path) -> None:
    """Two sweep folders of 4 cells (STORED_SWEEP, HALVING) hold the same bits: every search and confirm
    cell, sweep.parquet, ranking.json."""
    import pandas as pd
    from exp_helpers import assert_same_results

    def cells(out):
        return sorted(p.name for p in (out / "cells").iterdir())

    assert cells(a) == cells(b) and len(cells(a)) == 4
    for phase in ("cells", "confirm"):
        for cell in sorted(p.name for p in (a / phase).iterdir()) if (a / phase).exists() else []:
            assert_same_results(a / phase / cell, b / phase / cell)
    pd.testing.assert_frame_equal(pd.read_parquet(a / "sweep.parquet"), pd.read_parquet(b / "sweep.parquet"))
    assert (a / "ranking.json").read_text() == (b / "ranking.json").read_text()


def sweep_args(name: str) -> list[str]:
    """`gymlab sweep` arguments of SWEEPS[name] (quiet)."""
    algo, grid, sets = SWEEPS[name]
    grids = [a for k, v in grid.items() for a in ("--grid", f"{k}={','.join(v)}")]
    return ["sweep", algo, "CartPole-v0", *grids, *[a for s in sets for a in ("--set", s)], "--quiet"]


@functools.cache
def netns_problem() -> str | None:
    """Why no loopback-only namespace can be made here, or None when one can."""
    if shutil.which("unshare") is None or shutil.which("ip") is None:
        return "needs the unshare and ip commands (util-linux, iproute2)"
    probe = subprocess.run(netns_command(["ip", "-o", "link"]), capture_output=True, text=True)
    if probe.returncode != 0:
        return f"cannot make a private network namespace ({probe.stderr.strip()[:200]}); needs root or CAP_SYS_ADMIN"
    links = [line.split(":")[1].strip() for line in probe.stdout.splitlines()]
    if links != ["lo"]:
        return f"the namespace holds {links}, not loopback alone"
    return None


def require_netns() -> None:
    """Skip the calling test, with the reason, when Ray could not be confined to loopback."""
    pytest.importorskip("ray")
    problem = netns_problem()
    if problem:
        pytest.skip(f"Ray tests run only in a loopback-only network namespace: {problem}")


def netns_command(args: list[str]) -> list[str]:
    """`args` run inside a fresh network namespace with loopback up (exec: the pid stays the same)."""
    return ["unshare", "-n", "bash", "-c", 'ip link set lo up && exec "$@"', "netns", *map(str, args)]


def env(**extra: str) -> dict[str, str]:
    """This environment with two JAX host devices (the layout every backend in these tests gets)."""
    return {**os.environ, "XLA_FLAGS": TWO_DEVICES, "RAY_USAGE_STATS_ENABLED": "0", **extra}


def scenario(name: str, *args, timeout: float = 400, script: Path = SCENARIOS, **extra_env: str) -> dict:
    """Run `script` (scenarios.py) NAME ARGS in a namespace; its JSON report (the test fails on a non-zero
    exit)."""
    proc = subprocess.run(netns_command([sys.executable, script, name, *args]), capture_output=True,
                          text=True, timeout=timeout, env=env(**extra_env))
    assert proc.returncode == 0, f"scenario {name} failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-6000:]}"
    return json.loads(proc.stdout.strip().splitlines()[-1])


def descendants(pid: int) -> set[int]:
    """Every live process below `pid` (read from /proc)."""
    children: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        children.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    found, todo = set(), [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            if child not in found:
                found.add(child)
                todo.append(child)
    return found


def alive(pid: int) -> bool:
    """Whether `pid` is a running (not zombie) process."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def episodes_saved(out: Path) -> int:
    """Episodes in a results folder's checkpoint (0 when there is none yet)."""
    from safetensors import safe_open

    try:
        with safe_open(str(out / "checkpoint" / "state.safetensors"), framework="numpy") as f:
            return int(f.metadata()["episodes_done"])
    except Exception:  # not written yet, or being replaced
        return 0


def killed_locally(args: list, folder: Path, episodes: int, timeout: float = 240, **mode: str) -> int:
    """`gymlab args` on the local backend (CLI subprocess, env `mode`) SIGKILLed once `folder`'s checkpoint
    holds `episodes` episodes (or it ended, or `timeout` passed); the episodes the checkpoint then holds."""
    proc = subprocess.Popen([*CLI, *args], env=env(**mode), stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.monotonic() + timeout
    while episodes_saved(folder) < episodes and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    proc.kill()
    proc.wait()
    return episodes_saved(folder)


def interrupted_on_ray(args: list, saved_in: Path, episodes: int, gate: Path) -> str:
    """`gymlab args --backend ray` (CLI, in a namespace) sent SIGINT once `saved_in`'s checkpoint holds
    `episodes` episodes; asserts it exits 130 and leaves none of the processes it started; its stderr.
    The driver is gated (`gate` must never appear): after two chunks it waits, so on a loaded machine
    the signal still lands mid-run."""
    driver = subprocess.Popen(netns_command([*CLI, *args, "--backend", "ray", "--num-cpus-per-unit", "2"]),
                              env=env(GYMLAB_TEST_MODE="gated", GYMLAB_TEST_GATE=str(gate)),
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 600
    while episodes_saved(saved_in) < episodes:
        assert driver.poll() is None, f"the driver ended before {episodes} episodes: {driver.communicate()[1]}"
        assert time.monotonic() < deadline, f"no checkpoint of {episodes} episodes in 600 s"
        time.sleep(0.01)
    ray_processes = descendants(driver.pid)  # Ray's own processes and gymlab's worker
    driver.send_signal(signal.SIGINT)
    _, err = driver.communicate(timeout=120)
    assert driver.returncode == 130, err
    assert "interrupted after" in err and len(ray_processes) >= 3
    deadline = time.monotonic() + 30
    while any(alive(p) for p in ray_processes) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not [p for p in ray_processes if alive(p)]
    return err


@contextlib.contextmanager
def exclusive(lock: Path):
    """Hold an flock on `lock` (made with its folder) while the block runs: one process at a time."""
    lock.parent.mkdir(parents=True, exist_ok=True)
    with open(lock, "w") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        yield


def shared_report(tmp_path_factory, name: str, make) -> tuple[Path, dict]:
    """(ROOT, the JSON report of `make(ROOT)`), made once per test session in ROOT = a tmp folder `name`
    that pytest-xdist workers share, under a lock."""
    require_netns()
    base = tmp_path_factory.getbasetemp()
    root = (base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base) / name
    with exclusive(root.with_suffix(".lock")):
        if not (root / "report.json").exists():
            report = make(root)
            root.mkdir(exist_ok=True)
            (root / "report.json").write_text(json.dumps(report))
    return root, read_json(root / "report.json")


def read_json(path: Path) -> dict:
    return json.loads(Path(path).read_text())
