"""What the Ray tests run inside a loopback-only network namespace (see ray_helpers.scenario).

    python scenarios.py same ROOT   local references, the same experiments on Ray (2 workers of 2 CPUs),
                                    ROOT/partial-reinforce (started locally, killed) finished on Ray, and
                                    ROOT/ray1-reinforce on 2 workers of 1 CPU (1 device each)
    python scenarios.py kills ROOT  on one Ray (2 workers of 1 CPU): ROOT/experiment, a DQN experiment
                                    with its workers killed mid-unit (one by ray.kill, one by SIGKILL),
                                    then the same experiment not killed; ROOT/sweep, the same for a
                                    DQN sweep
    python scenarios.py sweep ROOT  local sweeps, the same sweeps on Ray (2 workers of 2 CPUs; one with
                                    successive halving), and ROOT/partial-sweep (started locally,
                                    killed) finished on Ray

Prints one JSON line (what the workers were, what was killed); the test compares the folders.
"""

from __future__ import annotations

import json
import os
import signal
import sys
import threading
import time
from pathlib import Path

from gymlab import _jax_setup

_jax_setup.configure(host_devices=2)  # the driver's own (local backend) layout: 2 devices, like the workers

from ray_helpers import HALVING, SMALL_DQN, SWEEPS, episodes_saved  # noqa: E402

from gymlab.backends.local import open_backend  # noqa: E402
from gymlab.backends.units import make_trainer  # noqa: E402
from gymlab.configs.experiment import parse_set, resolve_config  # noqa: E402
from gymlab.experiments.runner import run_experiment  # noqa: E402
from gymlab.sweeps.run import run_sweep  # noqa: E402


def config(algo: str, runs: int, episodes: int, chunk: int, *extra: tuple[str, str]) -> dict:
    overrides = [("runs", str(runs)), ("episodes", str(episodes)), ("chunk_episodes", str(chunk)), *extra]
    return resolve_config(algo, "CartPole-v0", overrides=overrides)


# the same experiments as test_ray_backend's TRAIN_RF and TRAIN_DQN
SAME = {"reinforce": config("reinforce", 20, 6, 2),
        "dqn": config("dqn", 4, 9, 3, *(tuple(s.split("=")) for s in SMALL_DQN))}


def workers_info(backend) -> list[dict]:
    return backend.ray.get([a.info.remote() for a in backend.actors])


def same(root: Path) -> dict:
    for algo, cfg in SAME.items():
        run_experiment(cfg, root / f"local-{algo}", progress=False, quiet=True)
    with open_backend("ray", num_cpus_per_unit=2, num_cpus=4, quiet=True) as backend:
        units = {}
        for algo, cfg in SAME.items():
            units[algo] = [list(r) for r in backend.session(cfg, make_trainer(cfg)).unit_runs]
            run_experiment(cfg, root / f"ray-{algo}", progress=False, quiet=True, backend=backend)
        resumed_from = episodes_saved(root / "partial-reinforce")
        run_experiment(SAME["reinforce"], root / "partial-reinforce", progress=False, quiet=True, backend=backend)
        workers = workers_info(backend)
    # one device per worker: portable numerics give a 2-device layout's bits (REINFORCE's vmapped update once
    # compiled otherwise on one device)
    with open_backend("ray", num_cpus_per_unit=1, num_cpus=2, quiet=True) as backend:
        run_experiment(SAME["reinforce"], root / "ray1-reinforce", progress=False, quiet=True, backend=backend)
        workers_1 = workers_info(backend)
    return {"workers": workers, "workers_1": workers_1, "units": units, "resumed_from": resumed_from}


def killed_mid_unit(backend, root: Path, train, saved_in: str, done: str, pids: list[int] | None = None) -> dict:
    """`train(out, backend)` into root/killed with both workers killed at once while the second (last,
    shorter) chunk runs, worker 0 by ray.kill, worker 1 by SIGKILL of its process (`pids[1]`, default
    the backend's first workers'); then into root/uninterrupted. `saved_in` is the folder (under root)
    whose checkpoint shows the first chunk done, `done` a final file. An empty compile cache
    (GYMLAB_CACHE_DIR, set by the test) makes that chunk's program compile for seconds in each worker,
    so the kills land inside units."""
    seen = {}
    saved_in, done = root / saved_in, root / done

    def killer():
        while episodes_saved(saved_in) < 3:
            time.sleep(0.005)
        seen.update(pids=pids or list(backend.pids), saved=episodes_saved(saved_in), complete=done.exists())
        backend.ray.kill(backend.actors[0], no_restart=False)
        os.kill(seen["pids"][1], signal.SIGKILL)

    thread = threading.Thread(target=killer, daemon=True)
    thread.start()
    train(root / "killed", backend)
    thread.join(timeout=5)
    seen["pids_after"] = [w["pid"] for w in workers_info(backend)]
    train(root / "uninterrupted", backend)
    return seen


# the killed experiment (chunks of 3 and 2 episodes); the killed sweep, SWEEPS["kill"], runs the same
# programs (2 runs per unit) but ends on a chunk of 1: a program its workers compile only then
KILLED = config("dqn", 4, 5, 3, *(tuple(s.split("=")) for s in SMALL_DQN))


def kills(root: Path) -> dict:
    with open_backend("ray", num_cpus_per_unit=1, num_cpus=2, quiet=True) as backend:
        experiment = killed_mid_unit(
            backend, root / "experiment", lambda out, b: run_experiment(KILLED, out, progress=False, quiet=True,
                                                                        backend=b),
            "killed", "killed/records.parquet")
        sweep = killed_mid_unit(backend, root / "sweep", lambda out, b: sweep_of("kill", out, b),
                                "killed/groups/search-g0", "killed/sweep.parquet", experiment["pids_after"])
    return {"experiment": experiment, "sweep": sweep}


def sweep_of(name: str, out: Path, backend=None) -> dict:
    algo, grid, sets = SWEEPS[name]
    return run_sweep(algo, "CartPole-v0", out, grid=grid, overrides=parse_set(sets), progress=False, quiet=True,
                     backend=backend)


def logged_units(backend) -> list:
    """The run slices of every `run_units` call on `backend`, from now on (what went to the workers)."""
    calls, real = [], backend.run_units

    def run_units(exp_config, work, n, keys=None):
        calls.append([[r.start, r.stop] for r, _ in work])
        return real(exp_config, work, n, keys=keys)

    backend.run_units = run_units
    return calls


def halving_of(out: Path, backend=None) -> dict:
    algo, grid, sets, halving = HALVING
    return run_sweep(algo, "CartPole-v0", out, grid=grid, overrides=parse_set(sets), progress=False, quiet=True,
                     backend=backend, **halving)


def sweep(root: Path) -> dict:
    for name in ("dqn", "reinforce"):
        sweep_of(name, root / f"local-sweep-{name}")
    halving_of(root / "local-halving")
    with open_backend("ray", num_cpus_per_unit=2, num_cpus=4, quiet=True) as backend:
        calls = logged_units(backend)
        units = {}
        for name in ("dqn", "reinforce"):
            sweep_of(name, root / f"ray-sweep-{name}", backend)
            units[name], calls[:] = list(calls), []
        halving_of(root / "ray-halving", backend)
        units["halving"], calls[:] = list(calls), []
        resumed_from = episodes_saved(root / "partial-sweep" / "groups" / "search-g0")
        sweep_of("reinforce", root / "partial-sweep", backend)
        return {"workers": workers_info(backend), "units": units, "resumed_units": calls, "resumed_from": resumed_from}


if __name__ == "__main__":
    name, root = sys.argv[1], Path(sys.argv[2])
    scenarios = {"same": same, "kills": kills, "sweep": sweep}
    print(json.dumps(scenarios[name](root)), flush=True)
