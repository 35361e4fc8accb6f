"""The PyTorch reference's runs of an experiment as an ordinary results folder (plot and report read it).

Each run trains `gymlab.reference` (imported lazily: torch is an optional extra) in a worker process
(`spawn`, one torch thread each) and is saved on its own as soon as it ends, in
DIR/runs/run_003.safetensors (records, final parameters, seconds; no pickle). Rerunning on the same
folder reuses every finished run, since reference runs are slow. When all are there the folder gets
gymlab's usual records.parquet, params/, summary.json and metadata.json (status complete).
config.yaml is the gymlab config with `env: gymnasium:ENV` and `reference: pytorch`; run i is seeded
by (seed, i) alone, through `run_seed`.
"""

from __future__ import annotations

import multiprocessing
import time
from pathlib import Path

import numpy as np

from gymlab.configs.experiment import ExperimentConfig
from gymlab.errors import ExperimentError
from gymlab.store import files as _io
from gymlab.store import records as records_mod
from gymlab.store.metadata import machine, now, recorded_command, versions

FRAMEWORK = "pytorch"
RUNS_DIR = "runs"


def run_seed(seed: int, run: int) -> int:
    """The integer seed of reference run `run` (Python random, torch and the Gymnasium env)."""
    return int(np.random.SeedSequence([seed, run]).generate_state(1)[0])


def run_file(out: Path, run: int) -> Path:
    """Where reference run `run` of the folder `out` is saved when it ends."""
    return Path(out) / RUNS_DIR / f"run_{run:03d}.safetensors"


def run_reference(exp_config: ExperimentConfig, out: str | Path, workers: int = 2, quiet: bool = True) -> Path:
    """Train the missing reference runs of `exp_config` (its env gymnasium:<id>) in `workers` processes,
    then write the folder's final files (config.yaml with `reference: pytorch`); the folder's path."""
    from gymlab.errors import ExperimentError
    from gymlab.experiments import runner
    from gymlab.store import lock as _lock

    out = Path(out)
    check_reference(exp_config)
    if runner.folder_status(out) == "foreign":
        raise ExperimentError(f"{out} exists and is not a gymlab results folder; refusing to write into it")
    out.mkdir(parents=True, exist_ok=True)
    with _lock.exclusive(out):  # one writer per folder, as the runner
        return _run_reference_locked(exp_config, out, workers, quiet)


def _run_reference_locked(exp_config: ExperimentConfig, out: Path, workers: int, quiet: bool) -> Path:
    from gymlab.experiments import runner

    if runner.prepare_folder(out, exp_config.to_dict() | {"reference": FRAMEWORK}) == "complete":
        return out
    (out / RUNS_DIR).mkdir(exist_ok=True)
    todo = [r for r in range(exp_config.runs) if not run_file(out, r).is_file()]
    if todo:
        ctx = multiprocessing.get_context("spawn")
        with ctx.Pool(min(workers, len(todo)), initializer=_one_thread) as pool:
            for run in pool.imap_unordered(_train_one, [(exp_config, str(out), r) for r in todo]):
                if not quiet:
                    print(f"reference run {run} done ({out})", flush=True)
    _finish(out, exp_config, workers)
    return out


def check_reference(exp_config: ExperimentConfig) -> None:
    """GymlabError without torch, ValueError for a config the reference cannot train; else nothing."""
    from gymlab import reference

    reference.check_config(exp_config.algo, exp_config.agent)


def _one_thread() -> None:
    import torch

    torch.set_num_threads(1)


def _train_one(job: tuple[ExperimentConfig, str, int]) -> int:
    """Worker: train one reference run and save it atomically; its index."""
    from gymlab import reference
    from gymlab.store import trees as _trees

    exp_config, out, run = job
    start = time.perf_counter()
    records, params = reference.train_run(
        exp_config.algo, exp_config.agent, exp_config.env.removeprefix("gymnasium:"),
        exp_config.episodes, run_seed(exp_config.seed, run),
    )
    seconds = time.perf_counter() - start
    arrays = {f"records/{k}": v for k, v in records.items()}
    arrays |= {f"params/{k}": v for k, v in _trees.flatten(params).items()}
    _io.write_arrays(run_file(Path(out), run), arrays, metadata={"run": str(run), "seconds": repr(seconds)})
    return run


def _finish(out: Path, exp_config: ExperimentConfig, workers: int) -> None:
    """records.parquet, params/, summary.json, metadata.json (last) from the saved runs."""
    from gymlab.stats import summary
    from gymlab.store import results

    runs, chunks, seconds = exp_config.runs, [], []
    (out / "params").mkdir(exist_ok=True)
    for run in range(runs):
        try:
            arrays, meta = _io.read_arrays(run_file(out, run))
        except Exception as e:  # safetensors raises several types for a damaged file
            raise ExperimentError(f"cannot read {run_file(out, run)} ({e}); "
                                  "remove it to train that run again") from None
        chunks.append({k.removeprefix("records/"): v[None] for k, v in arrays.items() if k.startswith("records/")})
        params = {k.removeprefix("params/"): v for k, v in arrays.items() if k.startswith("params/")}
        _io.write_arrays(results.params_path(out, run), params, metadata={"run": str(run)})
        seconds.append(float(meta["seconds"]))
    stacked = {k: np.concatenate([c[k] for c in chunks]) for k in chunks[0]}
    records_mod.write_parquet(out / "records.parquet", stacked)
    import torch

    meta = {
        "status": "complete", "episodes_done": exp_config.episodes, "episodes": exp_config.episodes,
        "runs": runs, "seed": exp_config.seed, "versions": versions() | {"torch": torch.__version__},
        "machine": machine(), "command": recorded_command(),
        # the runs' seconds as `workers` parallel processes take them (each run is timed on its own, so
        # runs reused from an earlier session count once)
        "wall_time_s": round(sum(seconds) / workers, 3), "compile_time_s": 0.0,
        "reference": {"framework": FRAMEWORK, "workers": workers, "run_seconds": [round(s, 3) for s in seconds]},
        "updated_at": now(),
    }
    summary.write_summary(out, exp_config.to_dict(), stacked, meta["wall_time_s"])
    _io.write_json(out / "metadata.json", meta)
