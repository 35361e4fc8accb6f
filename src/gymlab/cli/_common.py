"""What every command module of the CLI shares: option types, one-line errors, JSON output, a spinner.

Bad input prints `error: <one line>` on stderr and exits with status 2, without a traceback; Ctrl-C
during training saves the finished chunks and exits with status 130.
"""

from __future__ import annotations

import functools
import json
from pathlib import Path
from typing import Annotated, Any

import typer

from gymlab.errors import GymlabError

EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130

Quiet = Annotated[bool, typer.Option("--quiet", "-q", help="No progress bars or status lines.")]
Json = Annotated[bool, typer.Option("--json", help="Print a machine-readable JSON summary on stdout.")]
Dir = Annotated[Path, typer.Argument(help="A results folder written by `gymlab train`.", show_default=False)]
Backend = Annotated[str, typer.Option("--backend", metavar="local|ray",
                                      help="Where the runs train: local (this process) or ray (a Ray cluster, "
                                           "work units of runs; needs gymlab[ray]).")]
Address = Annotated[str | None, typer.Option("--address", metavar="HOST:PORT",
                                             help="Ray cluster to join (default: RAY_ADDRESS, else a local "
                                                  "Ray instance is started).", show_default=False)]
CpusPerUnit = Annotated[int, typer.Option("--num-cpus-per-unit", min=1, metavar="N",
                                          help="Ray: CPUs (= JAX host devices) per work unit.")]


def error(message: str) -> None:
    """Print `error: <first line of message>` on stderr."""
    lines = str(message).strip().splitlines()
    typer.echo(f"error: {lines[0] if lines else 'unknown error'}", err=True)


def user_errors(command):
    """Turn gymlab errors, config ValueErrors and OS errors into one line on stderr and exit 2."""

    @functools.wraps(command)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        from gymlab.errors import TrainingInterrupted

        try:
            return command(*args, **kwargs)
        except TrainingInterrupted as e:
            error(str(e))
            raise typer.Exit(EXIT_INTERRUPTED) from None
        except KeyboardInterrupt:  # before anything was finished (e.g. while compiling)
            error("interrupted; nothing new was finished")
            raise typer.Exit(EXIT_INTERRUPTED) from None
        except (GymlabError, ValueError, OverflowError, OSError) as e:
            error(str(e) or type(e).__name__)
            raise typer.Exit(EXIT_BAD_INPUT) from None

    return wrapper


def jax_command(command):
    """`user_errors`, and JAX set up (devices, compile cache) before the command imports it."""

    @functools.wraps(command)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        from gymlab import _jax_setup

        _jax_setup.configure()
        return command(*args, **kwargs)

    return user_errors(wrapper)


def emit_json(obj: Any) -> None:
    """`obj` as JSON on stdout (NaN and infinities as null)."""
    from gymlab.store.files import json_safe

    typer.echo(json.dumps(json_safe(obj), indent=2))


def print_table(title: str, columns: tuple[str, ...], rows: list[tuple], footer: tuple | None = None) -> None:
    """A rich table on stdout: `rows` of strings, an optional `footer` row after a rule."""
    from rich.console import Console
    from rich.table import Table

    t = Table(title=title)
    for col in columns:
        t.add_column(col, justify="right")
    for row in rows:
        t.add_row(*row)
    if footer is not None:
        t.add_section()
        t.add_row(*footer)
    Console().print(t)


class status:
    """A rich spinner on stderr while a block runs (nothing when quiet)."""

    def __init__(self, text: str, quiet: bool):
        self.text, self.quiet, self._status = text, quiet, None

    def __enter__(self):
        if not self.quiet:
            from rich.console import Console

            self._status = Console(stderr=True).status(self.text)
            self._status.__enter__()
        return self

    def __exit__(self, *exc):
        if self._status is not None:
            self._status.__exit__(*exc)
        return False
