"""The runner: all runs of an experiment trained together in chunks of episodes, each chunk saved.

After every chunk but the last the carries of all runs and the records so far go to one safetensors file,
`DIR/checkpoint/state.safetensors`, written atomically; a run killed at any moment (even SIGKILL)
resumes from the last finished chunk and, because every chunk is the same compiled program on the same
inputs, ends with records and parameters bit-identical to an uninterrupted run. After the last chunk
the final files are written (records.parquet, params/, summary.json, metadata.json last) and the
checkpoint is removed.
"""

from __future__ import annotations

import contextlib
import dataclasses
import shutil
import time
from pathlib import Path
from typing import Any

import numpy as np

from gymlab.experiments import _io, _trees, backend, records as records_mod
from gymlab.experiments import config as config_mod
from gymlab.experiments.errors import ExperimentError, TrainingInterrupted, first_line
from gymlab.experiments.metadata import CompileClock, machine, now, versions

CHECKPOINT_DIR = "checkpoint"
CHECKPOINT_FILE = "state.safetensors"


@dataclasses.dataclass
class _Progress:
    """What a checkpoint holds besides the carries."""

    chunks: list[dict[str, np.ndarray]]
    done: int = 0
    wall_time_s: float = 0.0
    compile_time_s: float = 0.0
    sessions: int = 0
    started_at: str = ""


def folder_status(out: Path) -> str:
    """"missing", "empty", "complete", "partial" (a gymlab folder not finished) or "foreign"."""
    out = Path(out)
    if not out.exists():
        return "missing"
    if not out.is_dir():
        return "foreign"
    if not any(out.iterdir()):
        return "empty"
    if not (out / "config.yaml").is_file():
        return "foreign"
    meta = _read_json(out / "metadata.json")
    if meta.get("status") == "complete" and (out / "records.parquet").is_file():
        return "complete"
    return "partial"


def run_experiment(
    exp_config: dict[str, Any], out_dir: str | Path, progress: bool = True, quiet: bool = False
) -> Path:
    """Train (or resume, or find complete) the experiment `exp_config` in `out_dir`; the folder's path.

    Refuses, writing nothing, an `out_dir` that holds another config or is not a results folder.
    Ctrl-C saves the finished chunks and raises TrainingInterrupted (whose message says how to resume).
    """
    out = Path(out_dir)
    say = _Say(quiet)
    if _prepare_folder(out, exp_config) == "complete":
        say(f"{out} is already complete; nothing to train (results: {out / 'records.parquet'})")
        return out
    session_start, compile_start = time.perf_counter(), CompileClock.seconds()
    algo = backend.get_algo(exp_config["algo"])
    trainer = algo.make_trainer(config_mod.agent_config(exp_config), exp_config["env"])
    batch = backend.batched(trainer)
    runs, episodes, chunk = exp_config["runs"], exp_config["episodes"], exp_config["chunk_episodes"]
    carries = batch.init(backend.run_keys(exp_config["seed"], runs))
    carries, state = _load_checkpoint(out, carries)
    if state.done:
        say(f"resuming {out} at episode {state.done} of {episodes}")
    state.sessions += 1
    state.started_at = state.started_at or now()
    _write_metadata(out, exp_config, "running", state, state.wall_time_s, state.compile_time_s)

    def elapsed() -> tuple[float, float]:
        return (state.wall_time_s + time.perf_counter() - session_start,
                state.compile_time_s + CompileClock.seconds() - compile_start)

    finished = False
    title = f"{exp_config['algo']} {exp_config['env']}, {runs} runs"
    with _progress_bar(progress and not quiet, title, episodes, state.done) as advance:
        try:
            while state.done < episodes:
                n = min(chunk, episodes - state.done)
                carries, chunk_records = batch.run_episodes(carries, n)
                chunk_records = {k: np.asarray(v) for k, v in _device_get(chunk_records).items()}
                with _io.deferred_sigint():
                    state.chunks.append(chunk_records)
                    state.done += n
                    if state.done < episodes:
                        _save_checkpoint(out, carries, state, *elapsed())
                    else:  # results written once: no checkpoint of the last chunk (a kill redoes it)
                        _finish(out, exp_config, trainer, carries, state, *elapsed())
                        finished = True
                advance(n)
        except KeyboardInterrupt:
            with _io.deferred_sigint():
                wall, compile_s = elapsed()
                _write_metadata(out, exp_config, "interrupted", state, wall, compile_s)
            raise TrainingInterrupted(
                f"interrupted after {state.done} of {episodes} episodes (saved); "
                f"run the same command with --out {out} to resume"
            ) from None
    if not finished:  # a checkpoint (of an older gymlab) that already held every episode
        with _io.deferred_sigint():
            _finish(out, exp_config, trainer, carries, state, *elapsed())
    say(f"done: {out}")
    return out


def _prepare_folder(out: Path, exp_config: dict[str, Any]) -> str:
    """Check `out` against `exp_config` (writing config.yaml into a new folder); its folder_status."""
    status = folder_status(out)
    if status == "foreign":
        raise ExperimentError(f"{out} exists and is not a gymlab results folder; refusing to write into it")
    if status in ("complete", "partial"):
        saved = config_mod.load_yaml_config(out / "config.yaml")
        differ = config_mod.config_differences(saved, exp_config)
        if differ:
            shown = ", ".join(differ[:5]) + (f" and {len(differ) - 5} more" if len(differ) > 5 else "")
            raise ExperimentError(
                f"{out} holds a different experiment (differs in {shown}); choose another --out"
            )
        for stale in out.rglob(f".*{_io.TMP_SUFFIX}"):
            stale.unlink(missing_ok=True)
        return status
    out.mkdir(parents=True, exist_ok=True)
    _io.write_yaml(out / "config.yaml", exp_config)
    return "new"


def _device_get(tree: Any) -> Any:
    """`tree` copied to host numpy arrays."""
    import jax

    return jax.device_get(tree)


def _save_checkpoint(out: Path, carries: Any, state: _Progress, wall: float, compile_s: float) -> None:
    """Carries, records so far and progress counters, in one atomically written file."""
    arrays = {f"carry/{k}": v for k, v in _trees.flatten(_device_get(carries)).items()}
    arrays.update({f"records/{k}": v for k, v in records_mod.concat_chunks(state.chunks).items()})
    meta = {"episodes_done": str(state.done), "wall_time_s": repr(wall), "compile_time_s": repr(compile_s),
            "sessions": str(state.sessions), "started_at": state.started_at}
    folder = out / CHECKPOINT_DIR
    folder.mkdir(exist_ok=True)
    _io.write_arrays(folder / CHECKPOINT_FILE, arrays, metadata=meta)


def _load_checkpoint(out: Path, template: Any) -> tuple[Any, _Progress]:
    """The saved carries (placed like `template`) and progress, or `template` and a fresh start."""
    import jax

    path = out / CHECKPOINT_DIR / CHECKPOINT_FILE
    if not path.is_file():
        return template, _Progress(chunks=[])
    try:
        arrays, meta = _io.read_arrays(path)
        done = int(meta["episodes_done"])
        state = _Progress(
            chunks=[], done=done, wall_time_s=float(meta["wall_time_s"]),
            compile_time_s=float(meta["compile_time_s"]), sessions=int(meta["sessions"]),
            started_at=meta.get("started_at", ""),
        )
    except Exception as e:  # safetensors raises several types for a damaged file
        raise ExperimentError(f"cannot read the checkpoint {path} ({first_line(e)}); remove it to start over") from None
    carry_arrays = {k.removeprefix("carry/"): v for k, v in arrays.items() if k.startswith("carry/")}
    restored = _trees.restore_like(template, carry_arrays, f"checkpoint {path}")
    carries = jax.tree.map(lambda saved, ref: jax.device_put(saved, ref.sharding), restored, template)
    recs = {k.removeprefix("records/"): v for k, v in arrays.items() if k.startswith("records/")}
    if recs:
        state.chunks = [recs]
    return carries, state


def _finish(out: Path, exp_config: dict, trainer: Any, carries: Any, state: _Progress, wall: float,
            compile_s: float) -> None:
    """Write the final files (metadata last, marking the folder complete) and drop the checkpoint."""
    from gymlab.experiments import results, stats

    host = _device_get(carries)
    params_dir = out / "params"
    params_dir.mkdir(exist_ok=True)
    for run in range(exp_config["runs"]):
        one = {k: v for k, v in _trees.flatten(_device_get(trainer.policy_params(_take(host, run)))).items()}
        _io.write_arrays(results.params_path(out, run), one, metadata={"run": str(run)})
    frame = records_mod.to_frame(records_mod.concat_chunks(state.chunks))
    _io.write_atomic(out / "records.parquet", lambda tmp: frame.to_parquet(tmp, index=False))
    meta = _metadata(exp_config, "complete", state, wall, compile_s)
    summary = stats.summarize(results.Results(config=exp_config, metadata=meta, records=frame))
    summary["wall_time_s"] = meta["wall_time_s"]
    _io.write_json(out / "summary.json", summary)
    _io.write_json(out / "metadata.json", meta)
    shutil.rmtree(out / CHECKPOINT_DIR, ignore_errors=True)


def _take(tree: Any, run: int) -> Any:
    """Run `run`'s slice of a batched pytree."""
    import jax

    return jax.tree.map(lambda x: x[run], tree)


def _write_metadata(out: Path, exp_config: dict, status: str, state: _Progress, wall: float,
                    compile_s: float) -> None:
    """Write metadata.json with `status` ("running" or "interrupted")."""
    _io.write_json(out / "metadata.json", _metadata(exp_config, status, state, wall, compile_s))


def _metadata(exp_config: dict, status: str, state: _Progress, wall: float, compile_s: float) -> dict:
    """The contents of metadata.json."""
    return {
        "status": status,
        "episodes_done": state.done,
        "episodes": exp_config["episodes"],
        "runs": exp_config["runs"],
        "seed": exp_config["seed"],
        "versions": versions(),
        "machine": machine(),
        "wall_time_s": round(wall, 3),
        "compile_time_s": round(compile_s, 3),
        "sessions": state.sessions,
        "started_at": state.started_at,
        "updated_at": now(),
    }


def _read_json(path: Path) -> dict:
    """A JSON object from `path`, or {} if it is missing or unreadable."""
    import json

    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}



class _Say:
    """Status lines on stderr unless quiet."""

    def __init__(self, quiet: bool):
        self.quiet = quiet

    def __call__(self, message: str) -> None:
        if not self.quiet:
            from rich.console import Console

            Console(stderr=True, highlight=False).print(message, markup=False, soft_wrap=True)


@contextlib.contextmanager
def _progress_bar(enabled: bool, title: str, total: int, completed: int):
    """A rich progress bar on stderr counting the episodes (of every run at once) with ETA; yields advance(k)."""
    if not enabled:
        yield lambda k: None
        return
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TextColumn("episodes"),
               TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn())
    with Progress(*columns, console=Console(stderr=True), transient=False) as bar:
        task = bar.add_task(title, total=total, completed=completed)
        yield lambda k: bar.advance(task, k)
