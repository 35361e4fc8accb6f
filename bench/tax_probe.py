"""Where the seconds of one `gymlab` command go: runs the CLI in this process with timers around its parts.

    python bench/tax_probe.py OUT.json train dqn CartPole-v0 --runs 20 --episodes 150 -q --out DIR

Writes OUT.json: seconds since the interpreter started (`start`: up to this script), the imports of
the heavy top-level packages (inclusive, outermost only), the runner's parts (init, each chunk, each
checkpoint, the final files; each label's time exclusive of the labels and imports nested in it),
the phase each of JAX's events happened in, JAX's own trace / lower / compile-or-cache-load events per program, and
`total` (start-up included). Nothing of gymlab is changed; functions are wrapped from outside, so the
numbers are those of the command as a user runs it, plus the probe's few microseconds.
"""

from __future__ import annotations

import contextlib
import importlib.abc
import importlib.machinery
import json
import sys
import time
from collections import defaultdict
from pathlib import Path

HEAVY = ("jax", "jaxlib", "scipy", "pandas", "pyarrow", "optax", "flax", "matplotlib", "torch", "ray",
         "tensorboard", "safetensors", "yaml", "rich", "typer", "gymnasium", "numpy")
T0 = time.perf_counter()
_times: dict[str, float] = defaultdict(float)
_events: list[dict] = []
_depth = [0]
_labels: list[str] = []  # the open frames' labels, innermost last (JAX's events are charged to it)
_stack = [0.0]  # per open frame: seconds spent in frames nested in it (so every label's time is exclusive)


@contextlib.contextmanager
def _frame(label: str):
    """Add the block's seconds, less those of frames nested in it, to _times[label]."""
    t = time.perf_counter()
    _stack.append(0.0)
    _labels.append(label)
    try:
        yield
    finally:
        elapsed = time.perf_counter() - t
        _times[label] += elapsed - _stack.pop()
        _stack[-1] += elapsed
        _labels.pop()


def _elapsed_since_exec() -> float:
    """Seconds since this process was started (from /proc), so interpreter start-up is counted too."""
    try:
        import os

        ticks = int(Path("/proc/self/stat").read_text().rsplit(")", 1)[1].split()[19])
        uptime = float(Path("/proc/uptime").read_text().split()[0])
        return uptime - ticks / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return 0.0


START = _elapsed_since_exec()


class _TimedLoader(importlib.abc.Loader):
    def __init__(self, inner, name):
        self.inner, self.name = inner, name

    def create_module(self, spec):
        return self.inner.create_module(spec)

    def exec_module(self, module):
        outermost = self.name.split(".")[0] in HEAVY and _depth[0] == 0
        _depth[0] += outermost
        try:
            if outermost:
                with _frame(f"import {self.name.split('.')[0]}"):
                    self.inner.exec_module(module)
            else:
                self.inner.exec_module(module)
        finally:
            _depth[0] -= outermost
        for attr, label in PATCHES.get(self.name, ()):
            timed(module, attr, label)


class _TimedFinder(importlib.abc.MetaPathFinder):
    """Times the first import of each HEAVY top-level package (only when no other HEAVY one is loading)
    and wraps the PATCHES of a module when it is imported (so the probe imports nothing early)."""

    def find_spec(self, name, path, target=None):
        if name.split(".")[0] not in HEAVY and name not in PATCHES:
            return None
        spec = importlib.machinery.PathFinder.find_spec(name, path)
        if spec is not None and spec.loader is not None:
            spec.loader = _TimedLoader(spec.loader, name)
        return spec


PATCHES = {  # module: (attribute, label); `Class.method` for methods
    "gymlab.backends.units": (("_LocalSession.init", "session.init"),
                              ("_LocalSession.advance", "chunk {n} (dispatch)")),
    "gymlab.experiments.runner": (("_device_get", "device_get (waits for chunks)"),
                                  ("_save_checkpoint", "checkpoint {n}"),
                                  ("finish_folder", "finish (final files)"), ("_write_metadata", "metadata (running)"),
                                  ("run_experiment", "run_experiment"), ("_load_checkpoint", "load checkpoint")),
    "gymlab.experiments.memory": (("check_fits", "memory check"),),
    "gymlab.store.files": (("write_arrays", "  write_arrays (params, checkpoints)"),),
    "gymlab.store.continuation": (("save", "  continuation.save"),),
    "gymlab.store.results": (("load", "results.load (after training)"),),
    "gymlab.stats.core": (("summarize", "  summarize"),),
    "gymlab.configs.experiment": (("resolve_config", "resolve_config"),),
}


def timed(owner, attr: str, label: str) -> None:
    """Wrap `owner.attr` so its calls add to _times[label] (label may hold {n}: the call's number)."""
    if "." in attr:
        cls, attr = attr.split(".")
        owner = getattr(owner, cls, None)
    inner = getattr(owner, attr, None)
    if inner is None:  # another gymlab version (bench/small_experiment.py --variant) may lack it
        return
    calls = [0]

    def wrapper(*args, **kwargs):
        calls[0] += 1
        with _frame(label.format(n=calls[0] - 1)):
            return inner(*args, **kwargs)

    setattr(owner, attr, wrapper)


def _listen(event: str, duration: float, **kw) -> None:
    _events.append({"event": event.rsplit("/", 1)[-1], "s": duration, "fun": kw.get("fun_name"),
                    "phase": _labels[-1] if _labels else ""})


def main(out_json: str, argv: list[str]) -> None:
    sys.meta_path.insert(0, _TimedFinder())
    t = time.perf_counter()
    from gymlab import _jax_setup, cli

    _times["import gymlab.cli"] = time.perf_counter() - t
    configure = _jax_setup.configure

    def configure_and_listen(*a, **k):
        configure(*a, **k)
        import jax.monitoring

        jax.monitoring.register_event_duration_secs_listener(_listen)

    _jax_setup.configure = configure_and_listen
    timed(_jax_setup, "configure", "configure (import jax, cache)")
    sys.argv = ["gymlab", *argv]
    try:
        cli.main()
    except SystemExit as e:
        if e.code not in (0, None):
            raise
    programs, in_phase = defaultdict(lambda: defaultdict(float)), defaultdict(lambda: defaultdict(float))
    for e in _events:
        programs[e["fun"] or "?"][e["event"]] += e["s"]
        in_phase[e["phase"]][e["event"]] += e["s"]
    loaded = sorted({m.split(".")[0] for m in sys.modules} & set(HEAVY))
    report = {"start": START, "loaded": loaded, "phases": dict(_times),
              "programs": {k: dict(v) for k, v in programs.items()},
              "events_in_phase": {k: dict(v) for k, v in in_phase.items()},
              "total": START + time.perf_counter() - T0}
    Path(out_json).write_text(json.dumps(report, indent=1))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2:])
