"""What metadata.json records about the software, the machine, the command and the time an experiment took.

The command is the one this process runs for the user: an entry point names it once with
`recording_command` (the CLI: its argv as typed, `gymlab train ...`; the Python API: the call,
`gymlab.train(...)`, through `records_call`), and every folder written meanwhile, a sweep's cells and a
reproduction's experiments included, records it. Without one, the process's own command line.
"""

from __future__ import annotations

import contextlib
import datetime
import functools
import importlib.metadata
import inspect
import os
import platform
import shlex
import sys
from collections.abc import Callable, Iterator
from typing import Any

_PACKAGES = ("gymlab", "jax", "jaxlib", "flax", "optax", "gymnasium", "numpy")
# jax.monitoring duration events that together are the time spent tracing, lowering and compiling.
COMPILE_EVENTS = (
    "/jax/core/compile/jaxpr_trace_duration",
    "/jax/core/compile/jaxpr_to_mlir_module_duration",
    "/jax/core/compile/backend_compile_duration",
)


class CompileClock:
    """Seconds JAX spends compiling, summed from jax.monitoring events (one listener per process)."""

    _total = 0.0
    _registered = False

    @classmethod
    def seconds(cls) -> float:
        """Compile seconds so far in this process."""
        if not cls._registered:
            import jax.monitoring

            jax.monitoring.register_event_duration_secs_listener(cls._listen)
            cls._registered = True
        return cls._total

    @classmethod
    def _listen(cls, event: str, duration: float, **_: Any) -> None:
        if event in COMPILE_EVENTS:
            cls._total += duration


def versions() -> dict[str, str | None]:
    """Installed versions of gymlab and the libraries results depend on, and of Python."""
    found: dict[str, str | None] = {}
    for name in _PACKAGES:
        try:
            found[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            found[name] = None
    found["python"] = platform.python_version()
    return found


def machine() -> dict[str, Any]:
    """The hardware and OS: architecture, CPU model, core count, JAX backend and device count."""
    import jax

    return {
        "platform": platform.platform(),
        "machine": platform.machine(),
        "cpu": _cpu_model(),
        "cpu_count": os.cpu_count(),
        "jax_backend": jax.default_backend(),
        "jax_devices": jax.device_count(),
    }


def _cpu_model() -> str:
    """The CPU's model name (from /proc/cpuinfo where there is one)."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def now() -> str:
    """The current UTC time, ISO 8601, to the second."""
    return datetime.datetime.now(datetime.UTC).replace(microsecond=0).isoformat()


def numerics_of(meta: dict) -> str:
    """The numerics level a folder's runs trained with; folders from before gymlab 0.4 recorded none and
    ran XLA's defaults, "fast"."""
    return str(meta.get("numerics", "fast"))


_command: list[str] = []  # the commands being recorded, outermost first


@contextlib.contextmanager
def recording_command(command: str) -> Iterator[None]:
    """Record `command` in the metadata of every folder written inside the block; an outer one wins
    (`gymlab.reproduce(...)` is the command of the experiments it trains)."""
    _command.append(command)
    try:
        yield
    finally:
        _command.pop()


def recorded_command() -> str:
    """The command being recorded, else the process's command line (`python script.py ...`)."""
    return _command[0] if _command else shlex.join(["python", *sys.argv])


def records_call(function: Callable) -> Callable:
    """`function` (a public `gymlab.<name>`) recording its call as typed, `gymlab.train('dqn', ..., runs=5)`."""
    signature = inspect.signature(function)

    @functools.wraps(function)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        with recording_command(call_text(f"gymlab.{function.__name__}", signature.bind(*args, **kwargs))):
            return function(*args, **kwargs)

    return wrapper


def call_text(name: str, bound: inspect.BoundArguments) -> str:
    """"name(a, b, key=value)": the arguments given (not the defaults), each as its repr; positional while
    no earlier parameter was left out."""
    parts, positional = [], True
    for key, param in bound.signature.parameters.items():
        if key not in bound.arguments:
            positional = False
            continue
        value = bound.arguments[key]
        if param.kind is inspect.Parameter.VAR_POSITIONAL:
            parts += map(repr, value)
        elif param.kind is inspect.Parameter.VAR_KEYWORD:
            parts += [f"{k}={v!r}" for k, v in value.items()]
        elif positional and param.kind is not inspect.Parameter.KEYWORD_ONLY:
            parts.append(repr(value))
        else:
            parts.append(f"{key}={value!r}")
    return f"{name}({', '.join(parts)})"


def experiment_metadata(exp_config: dict, status: str, state: Any, wall: float, compile_s: float) -> dict:
    """The contents of metadata.json; `state` is the runner's progress (done, sessions, started_at)."""
    from gymlab import _jax_setup

    return {
        "status": status,
        "episodes_done": state.done,
        "episodes": exp_config["episodes"],
        "runs": exp_config["runs"],
        "seed": exp_config["seed"],
        "versions": versions(),
        "machine": machine(),
        "numerics": _jax_setup.numerics(),
        "command": recorded_command(),
        "wall_time_s": round(wall, 3),
        "compile_time_s": round(compile_s, 3),
        "sessions": state.sessions,
        "started_at": state.started_at,
        "updated_at": now(),
    }
