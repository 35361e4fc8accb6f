"""The runner: all runs of an experiment trained together in chunks of episodes, each chunk saved.

After every chunk the carries of all runs and the records so far go to one safetensors file,
`DIR/checkpoint/state.safetensors`, written atomically; a run killed at any moment (even SIGKILL)
resumes from the last finished chunk and, because every chunk is the same compiled program on the same
inputs, ends with records and parameters bit-identical to an uninterrupted run. Checkpoints are only
taken at chunk boundaries (multiples of chunk_episodes): a short last chunk goes straight to the final
files. When all episodes are done the final files are written (records.parquet, params/, summary.json,
continuation.safetensors, metadata.json last) and the checkpoint is removed; continuation.safetensors
lets the same experiment with a larger `episodes` continue it (store/continuation.py).
"""

from __future__ import annotations

import dataclasses
import json
import shutil
import time
from pathlib import Path
from typing import Any

import numpy as np

from gymlab.backends import local, units
from gymlab.configs import algorithms
from gymlab.configs import experiment as config_mod
from gymlab.configs.experiment import ExperimentConfig
from gymlab.errors import ExperimentError, TrainingInterrupted, first_line
from gymlab.experiments import memory
from gymlab.experiments.progress import Say, progress_bar
from gymlab.store import continuation, lock
from gymlab.store import files as _io
from gymlab.store import records as records_mod
from gymlab.store import trees as _trees
from gymlab.store.metadata import CompileClock, experiment_metadata, now
from gymlab.store.run_source import RunSource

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
    config: dict[str, Any] | None = None  # the experiment's config mapping (compared on resume)


def folder_status(out: Path) -> str:
    """"missing", "empty", "complete", "partial" (a gymlab folder not finished) or "foreign"."""
    out = Path(out)
    if not out.exists():
        return "missing"
    if not out.is_dir():
        return "foreign"
    if not any(p.name != lock.LOCK_NAME for p in out.iterdir()):
        return "empty"
    if not (out / "config.yaml").is_file():
        return "foreign"
    meta = _read_json(out / "metadata.json")
    if meta.get("status") == "complete" and (out / "records.parquet").is_file():
        return "complete"
    return "partial"


def run_experiment(
    exp_config: ExperimentConfig, out_dir: str | Path, progress: bool = True, quiet: bool = False,
    tensorboard: str | Path | None = None, backend: Any = None, *, keys: Any = None, finish: Any = None,
) -> Path:
    """Train (or resume, continue, or find complete) the experiment `exp_config` in `out_dir`; the folder's path.

    Refuses, writing nothing, an `out_dir` that holds another config or is not a results folder, one
    that another process is writing (one writer per folder: `store/lock.py`), and a config whose estimated
    memory (`memory.check_fits`) exceeds what the machine has available (unless the backend's units hold
    the carries: Ray with storage); a folder whose config differs
    from `exp_config` only by fewer `episodes` is continued to the new budget (store/continuation.py).
    Ctrl-C saves the finished chunks and raises TrainingInterrupted (whose message says how to resume).
    With `tensorboard` (a folder), every run's scalars are written there after every chunk
    (experiments/tensorboard.py), also for a folder found complete. `backend` is where the runs train
    (local.LocalBackend(), the default, or a ray_backend.RayBackend); the folder and its checkpoints are
    the same for every backend, so one can resume another's. The trainer is its compile group's
    (`configs.experiment.structure`) and every run's traced values go into its carry (`run_hp`), so runs
    of one compile group share their programs. For sweeps (`sweeps/run.py`, any backend): `keys` replace
    the runs' keys and `finish(out, exp_config, trainer, source, state, wall, compile_s)` (`source` a
    store/run_source.RunSource of the final carries) writes the final files in place of `finish_folder`.
    """
    out = Path(out_dir)
    if getattr(backend, "storage", None) is None:  # units that checkpoint themselves: the driver holds no carry
        memory.check_fits(exp_config)  # before the folder is touched
    if folder_status(out) == "foreign":
        raise _io.not_a_folder(out, "gymlab results folder")
    tb = _tensorboard_module() if tensorboard is not None else None
    if tb is not None:
        tb.check_folder(tensorboard, exp_config.to_dict())
    out.mkdir(parents=True, exist_ok=True)
    with lock.exclusive(out):
        return _run_locked(exp_config, out, progress, quiet, (tb, tensorboard), backend, keys, finish or finish_folder)


def _run_locked(exp_config: ExperimentConfig, out, progress, quiet, tb_out, backend, keys, finish) -> Path:
    """`run_experiment` while this process holds the folder's lock."""
    tb, tensorboard = tb_out
    say = Say(quiet)
    status = prepare_folder(out, exp_config.to_dict())
    if status == "complete":
        if tb is not None:
            tb.export_tensorboard(out, tensorboard)
        say(f"{out} is already complete; nothing to train (results: {out / 'records.parquet'})")
        return out
    if status != "new":
        _check_numerics(out)
    session_start, compile_start = time.perf_counter(), CompileClock.seconds()
    trainer = units.make_trainer(exp_config)
    session = (backend or local.LocalBackend()).session(exp_config, trainer)
    if getattr(session, "stores_units", False):
        _run_stored(exp_config, out, status, trainer, session, keys, finish, (progress and not quiet, tb_out),
                    (session_start, compile_start))
        say(f"done: {out}")
        return out
    runs, episodes, chunk = exp_config.runs, exp_config.episodes, exp_config.chunk_episodes
    carries = session.init(algorithms.run_keys(exp_config.seed, runs) if keys is None else keys)
    hp = units.run_hp(exp_config, trainer)
    if hp:
        carries = units.with_hp(carries, hp)
    if status == "continue":
        _start_continuation(out, exp_config)
    carries, state = _load_checkpoint(out, exp_config, carries, hp)
    if state.done:  # a folder seeded by a sweep's halving (sweeps/halving.py) has had no session yet
        say(f"{'resuming' if state.sessions else 'continuing'} {out} at episode {state.done} of {episodes}")
    elapsed = _begin_session(out, exp_config, state, (session_start, compile_start))
    log = tb.TensorBoardLog(tensorboard, exp_config.to_dict()) if tb is not None else None
    try:
        if log is not None and state.chunks:  # what an earlier session may not have written yet
            log.write(records_mod.concat_chunks(state.chunks), 0)
        with progress_bar(progress and not quiet, _title(exp_config), episodes, state.done) as advance:
            try:
                carries, boundary = _run_chunks(out, session, carries, state, (episodes, chunk), log, elapsed, advance)
            except KeyboardInterrupt:
                with _io.deferred_sigint():
                    wall, compile_s = elapsed()
                    _write_metadata(out, exp_config, "interrupted", state, wall, compile_s)
                raise TrainingInterrupted(
                    f"interrupted after {state.done} of {episodes} episodes (saved); "
                    f"run the same command with --out {out} to resume"
                ) from None
        with _io.deferred_sigint():
            finish(out, exp_config, trainer, RunSource.held(_device_get(carries), boundary, state.done), state,
                   *elapsed())
    finally:
        if log is not None:
            log.close()
    say(f"done: {out}")
    return out


def _run_chunks(out: Path, session: Any, carries: Any, state: _Progress, budget: tuple[int, int], log: Any,
                elapsed: Any, advance: Any) -> tuple[Any, tuple[dict[str, np.ndarray], int] | None]:
    """Train chunks until `budget` = (episodes, chunk_episodes), with a checkpoint at every chunk boundary
    and the new records to `log`; (carries, the boundary's (carries, episode) if a short chunk followed it)."""
    episodes, chunk = budget
    boundary = None
    while state.done < episodes:
        n = min(chunk, episodes - state.done)
        if n < chunk:
            boundary = (_host_copy(carries), state.done)
        carries, chunk_records = session.advance(carries, n)
        chunk_records = {k: np.asarray(v) for k, v in _device_get(chunk_records).items()}
        with _io.deferred_sigint():
            state.chunks.append(chunk_records)
            state.done += n
            if n == chunk:  # a checkpoint is always at a chunk boundary (continuation.py)
                _save_checkpoint(out, carries, state, *elapsed())
        if log is not None:
            log.write(chunk_records, state.done - n)
            log.flush()
        advance(n)
    return carries, boundary


def _run_stored(exp_config: ExperimentConfig, out: Path, status: str, trainer: Any, session: Any, keys: Any,
                finish: Any, output: tuple[bool, tuple[Any, Any]], clocks: tuple[float, float]) -> None:
    """`_run_locked` for a session whose units checkpoint themselves (backends/stored.py): the driver holds
    no carries; the folder's own checkpoint, if it has one, seeds the units; TensorBoard is written at the end."""
    show, (tb, tensorboard) = output
    keys = np.asarray(algorithms.run_keys(exp_config.seed, exp_config.runs) if keys is None else keys)
    if status == "continue":
        _start_continuation(out, exp_config)
    seed, state = _read_checkpoint(out, exp_config.to_dict())
    if seed is not None:
        units.check_traced(f"the checkpoint {out / CHECKPOINT_DIR / CHECKPOINT_FILE}", seed[0],
                           units.run_hp(exp_config, trainer))
    elapsed = _begin_session(out, exp_config, state, clocks)
    with progress_bar(show, _title(exp_config), exp_config.episodes, state.done) as advance:
        def on_progress(done: int) -> None:
            if done > state.done:
                advance(done - state.done)
                state.done = done
                _write_metadata(out, exp_config, "running", state, *elapsed())

        try:
            source, records = session.train(out, keys, units.run_hp(exp_config, trainer), seed, on_progress)
        except KeyboardInterrupt:
            with _io.deferred_sigint():
                _write_metadata(out, exp_config, "interrupted", state, *elapsed())
            raise TrainingInterrupted(f"interrupted with every unit at episode {state.done} or later of "
                                      f"{exp_config.episodes} (saved in storage); run the same command to resume"
                                      ) from None
    state.chunks, state.done = [records], exp_config.episodes
    with _io.deferred_sigint():
        finish(out, exp_config, trainer, source, state, *elapsed())
    session.cleanup()
    if tb is not None:
        tb.export_tensorboard(out, tensorboard)


def _begin_session(out: Path, exp_config: ExperimentConfig, state: _Progress, clocks: tuple[float, float]) -> Any:
    """Count this session in `state` and mark the folder running; elapsed() -> (wall, compile seconds) of
    all sessions so far, this one measured from `clocks` (its perf_counter and CompileClock at start)."""
    state.sessions += 1
    state.started_at = state.started_at or now()
    _write_metadata(out, exp_config, "running", state, state.wall_time_s, state.compile_time_s)

    def elapsed() -> tuple[float, float]:
        return (state.wall_time_s + time.perf_counter() - clocks[0],
                state.compile_time_s + CompileClock.seconds() - clocks[1])

    return elapsed


def _title(exp_config: ExperimentConfig) -> str:
    return f"{exp_config.algo} {exp_config.env}, {exp_config.runs} runs"


def _tensorboard_module() -> Any:
    """experiments/tensorboard.py, imported only when TensorBoard output is asked for."""
    from gymlab.experiments import tensorboard

    return tensorboard


def prepare_folder(out: Path, new: dict[str, Any]) -> str:
    """Check `out` against the config mapping `new` (what config.yaml is to hold; written into a new
    folder, or a partial one whose budget grows); its folder_status, or "continue" for a complete
    folder to continue to more episodes."""
    status = folder_status(out)
    if status in ("complete", "partial"):
        saved = config_mod.load_yaml_config(out / "config.yaml")
        differ = config_mod.config_differences(saved, new)
        grows = continuation.check_extension(out, saved, new, differ)
        if differ and not grows:
            shown = ", ".join(differ[:5]) + (f" and {len(differ) - 5} more" if len(differ) > 5 else "")
            raise ExperimentError(
                f"{out} holds a different experiment (differs in {shown}); choose another --out"
            )
        _check_files(out, status, new)  # before anything in the folder changes
        for stale in out.rglob(f".*{_io.TMP_SUFFIX}"):
            stale.unlink(missing_ok=True)
        if grows and status == "complete":
            return "continue"
        if grows:  # a partial folder: its checkpoint is at a chunk boundary, the new budget follows on
            _io.write_yaml(out / "config.yaml", new)
        return status
    _io.write_yaml(out / "config.yaml", new)
    return "new"


def _check_files(out: Path, status: str, new: dict[str, Any]) -> None:
    """Refuse a folder whose files do not match their checksums (store/checksums.py), or whose checkpoint
    was saved by another experiment than `new` (config.yaml changed since): what a complete folder's rerun
    or continuation and a resume read."""
    if status == "complete":
        from gymlab.store import results

        results.check_files(out, int(new["runs"]))
        continuation.check(out)
    else:
        _read_checkpoint(out, new)


def _check_numerics(out: Path) -> None:
    """Refuse to train on in a folder whose earlier sessions ran with other numerics than this process's
    (a folder written before gymlab recorded them ran with XLA's defaults: "fast")."""
    from gymlab import _jax_setup
    from gymlab.store.metadata import numerics_of

    before, now_ = numerics_of(_read_json(out / "metadata.json")), _jax_setup.numerics()
    if before != now_:
        raise ExperimentError(f"{out} was trained with {before} numerics and this process runs {now_}: a run's "
                              f"bits depend on them, so go on with --numerics {before}")


def _start_continuation(out: Path, exp_config: ExperimentConfig) -> None:
    """Make the checkpoint a complete folder continues from, then mark the folder partial (continuation.py)."""
    carries, recs, done, meta = continuation.load(out, exp_config.runs)
    state = _Progress(chunks=[recs], done=done, wall_time_s=float(meta.get("wall_time_s") or 0.0),
                      compile_time_s=float(meta.get("compile_time_s") or 0.0),
                      sessions=int(meta.get("sessions") or 0), started_at=str(meta.get("started_at", "")),
                      config=exp_config.to_dict())
    _save_checkpoint(out, carries, state, state.wall_time_s, state.compile_time_s)
    continuation.mark_running(out, exp_config.to_dict(), meta, done)


def seed_folder(out: Path, exp_config: ExperimentConfig, flat_carries: dict[str, np.ndarray],
                records: dict[str, np.ndarray], done: int) -> None:
    """Make the empty folder `out` a partial one of `exp_config` at episode `done` (a chunk boundary): its
    checkpoint the flattened carries and the [runs, done] records of its first `done` episodes, so that
    `run_experiment` continues from there (a sweep's successive halving: sweeps/halving.py)."""
    state = _Progress(chunks=[records], done=done, started_at=now(), config=exp_config.to_dict())
    _io.write_yaml(out / "config.yaml", exp_config.to_dict())
    _save_checkpoint(out, flat_carries, state, 0.0, 0.0)
    _write_metadata(out, exp_config, "running", state, 0.0, 0.0)


def _host_copy(carries: Any) -> dict[str, np.ndarray]:
    """The carries as flattened host arrays, copied (kept while later chunks run)."""
    return {k: np.array(v, copy=True) for k, v in _trees.flatten(_device_get(carries)).items()}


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
    if state.config is not None:
        meta["config"] = json.dumps(state.config)
    folder = out / CHECKPOINT_DIR
    folder.mkdir(exist_ok=True)
    _io.write_arrays(folder / CHECKPOINT_FILE, arrays, metadata=meta)


def _read_checkpoint(out: Path, config: dict[str, Any]) -> tuple[tuple[dict, dict, int] | None, _Progress]:
    """((flattened carries, records, episodes) of the folder's checkpoint, or None; its progress, to be
    continued with the experiment `config`). A checkpoint damaged, or saved with a config that differs
    from `config` in more than `episodes` (the budget a resume may grow), is a one-line ExperimentError."""
    path = out / CHECKPOINT_DIR / CHECKPOINT_FILE
    if not path.is_file():
        return None, _Progress(chunks=[], config=config)
    try:
        arrays, meta = _io.read_arrays(path, remedy="remove it to start over (or train into another --out)")
        done = int(meta["episodes_done"])
        state = _Progress(
            chunks=[], done=done, wall_time_s=float(meta["wall_time_s"]),
            compile_time_s=float(meta["compile_time_s"]), sessions=int(meta["sessions"]),
            started_at=meta.get("started_at", ""), config=config,
        )
        saved_config = json.loads(meta["config"]) if "config" in meta else None  # none in an older gymlab's
    except ExperimentError:
        raise
    except Exception as e:  # safetensors raises several types for a damaged file
        raise ExperimentError(f"cannot read the checkpoint {path} ({first_line(e)}); remove it to start over") from None
    differ = [] if saved_config is None else [k for k in config_mod.config_differences(saved_config, config)
                                              if k != "episodes"]
    if differ:
        raise ExperimentError(f"the checkpoint {path} was saved with other {', '.join(differ[:5])} than "
                              f"{out / 'config.yaml'} holds (changed since); put it back, or train into another --out")
    carry_arrays, recs = _trees.prefixed(arrays, "carry/"), _trees.prefixed(arrays, "records/")
    if recs:
        state.chunks = [recs]
    return (carry_arrays, recs, done), state


def _load_checkpoint(out: Path, exp_config: ExperimentConfig, template: Any, hp: dict[str, np.ndarray]
                     ) -> tuple[Any, _Progress]:
    """The saved carries (placed like `template`; traced fields added since may be absent) and progress,
    or `template` and a fresh start; the saved traced values must be the runs' `hp` (units.check_traced)."""
    import jax

    saved, state = _read_checkpoint(out, exp_config.to_dict())
    if saved is None:
        return template, state
    path = out / CHECKPOINT_DIR / CHECKPOINT_FILE
    units.check_traced(f"the checkpoint {path}", saved[0], hp)
    restored = _trees.restore_like(template, saved[0], f"checkpoint {path}", units.added_carry_arrays(exp_config))
    # placed like the template's device arrays; a backend with host (numpy) carries keeps them on the host
    carries = jax.tree.map(lambda saved, ref: jax.device_put(saved, ref.sharding) if isinstance(ref, jax.Array)
                           else saved, restored, template)
    return carries, state


def finish_folder(out: Path, exp_config: ExperimentConfig, trainer: Any, source: RunSource, state: _Progress,
                  wall: float, compile_s: float) -> None:
    """Write the final files from the runs' final carries `source` (the continuation state at the last
    chunk boundary; metadata last, marking the folder complete) and drop the checkpoint."""
    from gymlab.stats import summary
    from gymlab.store import results

    params_dir = out / "params"
    params_dir.mkdir(exist_ok=True)
    for run in range(exp_config.runs):
        one = _trees.flatten(_take(trainer.policy_params(source.take(range(run, run + 1))), 0))
        _io.write_arrays(results.params_path(out, run), one, metadata={"run": str(run)})
    recs = records_mod.concat_chunks(state.chunks)
    records_mod.write_parquet(out / "records.parquet", recs)
    meta = experiment_metadata(exp_config.to_dict(), "complete", state, wall, compile_s)
    summary.write_summary(out, exp_config.to_dict(), recs, meta["wall_time_s"])
    continuation.save(out, source.continuation_parts(), source.continuation_done)
    _io.write_json(out / "metadata.json", meta)
    shutil.rmtree(out / CHECKPOINT_DIR, ignore_errors=True)


def _take(tree: Any, run: int) -> Any:
    """Run `run`'s slice of a batched pytree."""
    import jax

    return jax.tree.map(lambda x: x[run], tree)


def _write_metadata(out: Path, exp_config: ExperimentConfig, status: str, state: _Progress, wall: float,
                    compile_s: float) -> None:
    """Write metadata.json with `status` ("running" or "interrupted")."""
    _io.write_json(out / "metadata.json", experiment_metadata(exp_config.to_dict(), status, state, wall, compile_s))


def _read_json(path: Path) -> dict:
    """A JSON object from `path`, or {} if it is missing or unreadable (folder_status only guesses)."""
    try:
        return _io.read_json_object(path, "metadata file")
    except ExperimentError:
        return {}
