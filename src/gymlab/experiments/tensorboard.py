"""TensorBoard event files of an experiment: one TensorBoard run per gymlab run (OUT/run_000, ...).

Each episode of run r becomes two events in OUT/run_{r:03d}: the scalars `episode/<name>` at step =
the episode (counted from 0, as in records.parquet) and `env_steps/<name>` at step = its `cum_steps`,
for <name> in length, return, loss, value_mean and (DQN) epsilon, as float32 like the records (a NaN
loss stays NaN). Written with TensorBoard's own event-file writer (the one PyTorch's SummaryWriter
uses), so `tensorboard --logdir OUT` overlays the runs.

Writing is idempotent: at start the events already in a run's files are read back, and only later
episodes are written (every session appends a new event file), so a resumed or continued experiment
and a repeated export add each episode exactly once. OUT/gymlab-experiment.yaml names the experiment;
events of another experiment are refused.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from gymlab.configs import experiment as config_mod
from gymlab.errors import ExperimentError
from gymlab.store import files as _io

METRICS = ("length", "return", "loss", "value_mean", "epsilon")
AXES = ("episode", "env_steps")  # tag prefixes: step = episode index, step = cum_steps
MARKER = "gymlab-experiment.yaml"
INSTALL_HINT = "TensorBoard output needs the tensorboard extra: pip install 'gymlab[tensorboard]'"


def run_dir(root: str | Path, run: int) -> Path:
    """The TensorBoard run folder of gymlab run `run`."""
    return Path(root) / f"run_{run:03d}"


def _protos() -> tuple[Any, Any, Any]:
    """(EventFileWriter, event_pb2, summary_pb2) from the tensorboard package; ExperimentError without it."""
    try:
        from tensorboard.compat.proto import event_pb2, summary_pb2
        from tensorboard.summary.writer.event_file_writer import EventFileWriter
    except ImportError:
        raise ExperimentError(INSTALL_HINT) from None
    return EventFileWriter, event_pb2, summary_pb2


def written_steps(folder: Path) -> dict[str, int]:
    """The largest step of each axis's `length` tag in the event files of `folder` (-1 if none)."""
    from tensorboard.backend.event_processing.event_file_loader import RawEventFileLoader

    _, event_pb2, _ = _protos()
    last = {axis: -1 for axis in AXES}
    probes = {f"{axis}/length": axis for axis in AXES}
    for file in sorted(folder.glob("*tfevents*")) if folder.is_dir() else ():
        for raw in RawEventFileLoader(str(file)).Load():  # stops quietly at a truncated last record
            event = event_pb2.Event.FromString(raw)
            for value in event.summary.value:
                axis = probes.get(value.tag)
                if axis is not None:
                    last[axis] = max(last[axis], event.step)
    return last


def _wait_past_newest_file(folder: Path) -> None:
    """Return once this second is later than the second in every event file name in `folder`.

    TensorBoard reads a run's files in name order, and a name is the second it was made, then pid and a
    counter that is not zero-padded: a second session's file made within the same second can sort first,
    and its reader then drops the earlier session's events as out of order.
    """
    seconds = [int(p.name.split(".")[3]) for p in folder.glob("events.out.tfevents.*")
               if p.name.split(".")[3].isdigit()]
    while seconds and int(time.time()) <= max(seconds):
        time.sleep(0.05)


class TensorBoardLog:
    """Event writers for the runs of one experiment under `root`; `write` appends what is not there yet."""

    def __init__(self, root: str | Path, exp_config: dict[str, Any]):
        self.root = Path(root)
        self._writer_cls, self._event_pb2, self._summary_pb2 = _protos()
        check_folder(self.root, exp_config)
        self.root.mkdir(parents=True, exist_ok=True)
        _io.write_yaml(self.root / MARKER, exp_config)
        self._last = [written_steps(run_dir(self.root, r)) for r in range(int(exp_config["runs"]))]
        self._writers: dict[int, Any] = {}

    def write(self, records: dict[str, np.ndarray], first_episode: int) -> int:
        """Events of `records` (arrays [runs, n] of episodes first_episode...) not yet written; their count."""
        metrics = [m for m in METRICS if m in records]
        cum = np.asarray(records["cum_steps"]).astype(np.int64)
        values = {m: np.asarray(records[m]).astype(np.float32) for m in metrics}
        count = 0
        for run, last in enumerate(self._last):
            for i in range(cum.shape[1]):
                for axis, step in (("episode", first_episode + i), ("env_steps", int(cum[run, i]))):
                    if step > last[axis]:
                        self._add(run, axis, step, [(m, values[m][run, i]) for m in metrics])
                        last[axis] = step
                        count += 1
        return count

    def write_frame(self, frame: Any) -> int:
        """`write` of a records DataFrame (one row per run and episode, as records.parquet)."""
        first = int(frame["episode"].min()) if len(frame) else 0
        return self.write(to_arrays(frame, len(self._last)), first) if len(frame) else 0

    def _add(self, run: int, axis: str, step: int, values: list[tuple[str, np.float32]]) -> None:
        """One event of the scalars `axis/<name>` at `step` in run `run`'s file."""
        if run not in self._writers:
            folder = run_dir(self.root, run)
            folder.mkdir(parents=True, exist_ok=True)
            _wait_past_newest_file(folder)
            self._writers[run] = self._writer_cls(str(folder), max_queue_size=1000, filename_suffix=".gymlab")
        summary = self._summary_pb2.Summary(
            value=[self._summary_pb2.Summary.Value(tag=f"{axis}/{m}", simple_value=float(v)) for m, v in values])
        self._writers[run].add_event(self._event_pb2.Event(wall_time=time.time(), step=step, summary=summary))

    def flush(self) -> None:
        """Everything written so far, on disk (TensorBoard shows it at its next reload)."""
        for writer in self._writers.values():
            writer.flush()

    def close(self) -> None:
        """Flush and close the event files."""
        for writer in self._writers.values():
            writer.close()
        self._writers.clear()


def to_arrays(frame: Any, runs: int) -> dict[str, np.ndarray]:
    """A records DataFrame (sorted by run, then episode; the same episodes in every run) as [runs, n] arrays."""
    frame = frame.sort_values(["run", "episode"], kind="stable")
    return {c: frame[c].to_numpy().reshape(runs, -1) for c in frame.columns if c not in ("run", "episode")}


def export_tensorboard(results_dir: str | Path, out: str | Path) -> Path:
    """Write the TensorBoard events of the finished results folder `results_dir` into `out`; `out`.

    Safe to repeat, and to point at the folder a training run wrote with `tensorboard=out`: only
    episodes that are not there yet are added.
    """
    from gymlab.store import results

    res = results.load(results_dir)
    log = TensorBoardLog(out, res.config)
    try:
        log.write_frame(res.records)
    finally:
        log.close()
    return Path(out)


def check_folder(root: str | Path, exp_config: dict[str, Any]) -> None:
    """ExperimentError unless `root` is new or holds the events of this experiment (episodes may grow)."""
    root = Path(root)
    _protos()
    marker = root / MARKER
    if marker.is_file():
        saved = config_mod.load_yaml_config(marker)
        differ = [k for k in config_mod.config_differences(saved, exp_config) if k != "episodes"]
        if differ:
            raise ExperimentError(f"{root} holds TensorBoard events of another experiment "
                                  f"(differs in {', '.join(differ[:5])}); choose another TensorBoard folder")
    elif root.exists() and not root.is_dir():
        raise ExperimentError(f"{root} exists and is not a folder; choose another TensorBoard folder")
