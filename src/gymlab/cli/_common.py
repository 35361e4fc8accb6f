"""What every command module of the CLI shares: option types, one-line errors, JSON output, a spinner.

Common options, defined here once (`Quiet`, `Json`) and taken by every command where they make sense:

    --quiet/-q  every command but `presets` (whose printout is all it makes): no progress bars or status
                lines; a command whose product is files (train, render, reproduce, plot, report, export,
                faithfulness) then prints nothing, one whose product is a printout (evaluate, sweep,
                validate) still prints that. Errors still go to stderr.
    --json      every command: one JSON value on stdout describing what the command made (an object: its
                files, its numbers; `presets`: the list of presets), and nothing else on stdout.

Bad input prints `error: <one line>` on stderr and exits with status 2, without a traceback; Ctrl-C
during training saves the finished chunks and exits with status 130.
"""

from __future__ import annotations

import functools
import json
from pathlib import Path
from typing import Annotated, Any

import typer

from gymlab.agents.registry import ALGORITHMS
from gymlab.errors import GymlabError

ALGORITHM_CHOICES = ", ".join(ALGORITHMS)  # for the help of ALGO arguments

EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130

Quiet = Annotated[bool, typer.Option("--quiet", "-q", help="No progress bars, status lines or lists of the files "
                                                            "written (errors still go to stderr).")]
Json = Annotated[bool, typer.Option("--json", help="Print JSON on stdout describing what the command made "
                                                   "(nothing else goes to stdout).")]
Dir = Annotated[Path, typer.Argument(help="A results folder written by `gymlab train`.", show_default=False)]
Backend = Annotated[str, typer.Option("--backend", metavar="local|ray",
                                      help="Where the runs train: local (this process) or ray (a Ray cluster, "
                                           "work units of runs; needs gymlab[ray]).")]
Address = Annotated[str | None, typer.Option("--address", metavar="HOST:PORT",
                                             help="Ray cluster to join (default: RAY_ADDRESS, else a local "
                                                  "Ray instance is started).", show_default=False)]
StorageUri = Annotated[str | None, typer.Option(
    "--storage", metavar="URI", show_default=False,
    help="Ray: a directory every node reaches (or file://, s3://, gs:// URI) where each work unit checkpoints "
         "itself; units then advance on their own and the driver holds no run's state. Without it the driver "
         "holds and checkpoints every run's state, which stops scaling once gathering it each chunk takes "
         "as long as training it (docs/how-to/ray.md).")]
Numerics = Annotated[str, typer.Option(
    "--numerics", metavar="portable|fast",
    help="portable: the same bits on any x86-64 CPU and core count (XLA's code capped at SSE4.2, no run-time "
         "chosen kernels); fast: XLA's defaults, which follow this CPU (docs/explanation/determinism.md).")]
CpusPerUnit = Annotated[int, typer.Option("--num-cpus-per-unit", min=1, metavar="N",
                                          help="Ray: CPUs (= JAX host devices) per work unit.")]


def error(message: str) -> None:
    """Print `error: <first line of message>` on stderr."""
    lines = str(message).strip().splitlines()
    typer.echo(f"error: {lines[0] if lines else 'unknown error'}", err=True)


def usage_line(e: Exception, args: list[str]) -> str:
    """A usage error of the command line `args` in gymlab's words: a bad value of a ranged option (every
    one a whole number) as "--episodes must be >= 1, got 0" (typer words it as pydantic does); any other
    as click words it."""
    param, message = getattr(e, "param", None), e.format_message()
    low, high = getattr(param, "min", None), getattr(param, "max", None)
    value = option_value(param.opts, args) if low is not None or high is not None else None
    if value is None:
        return message
    name = param.opts[0]
    if not value.strip().lstrip("+-").isdigit():
        return f"{name} expects a whole number, got {value!r}"
    if low is not None and int(value) < low:
        return f"{name} must be >= {low}, got {value}"
    if high is not None and int(value) > high:
        return f"{name} must be <= {high}, got {value}"
    return message


def option_value(names: list[str], args: list[str]) -> str | None:
    """The value the last of options `names` has in `args` (`--opt V` or `--opt=V`), or None."""
    found = None
    for i, word in enumerate(args):
        if word == "--":
            break
        if word in names and i + 1 < len(args):
            found = args[i + 1]
        elif word.partition("=")[0] in names and "=" in word:
            found = word.partition("=")[2]
    return found


def option_without_value(group: Any, args: list[str]) -> str | None:
    """The error for an option whose value is missing because the next word is another option of the
    command (click would take it as the value: `--set --runs 2`), or None. `group` is the click group."""
    sub = getattr(group, "commands", {}).get(args[0]) if args else None
    options = [p for p in getattr(sub, "params", ()) if getattr(p, "param_type_name", "") == "option"]
    names = {n for p in options for n in (*p.opts, *p.secondary_opts)} | {"--help"}
    taking = {n for p in options if not (p.is_flag or p.count) for n in p.opts}
    for word, after in zip(args[1:], args[2:]):
        if word == "--":
            break
        if word in taking and after.partition("=")[0] in names:
            return f"{word} lacks a value (the next word is the option {after})"
    return None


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

        _jax_setup.configure(numerics=kwargs.get("numerics"))  # XLA reads its flags when JAX starts
        return command(*args, **kwargs)

    return user_errors(wrapper)


def emit_json(obj: Any) -> None:
    """`obj` as JSON on stdout (NaN and infinities as null, paths as strings)."""
    from gymlab.store.files import json_safe

    typer.echo(json.dumps(json_safe(obj), indent=2, default=str))  # paths as strings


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


def print_plain_table(title: str, columns: tuple[str, ...], rows: list[tuple[str, ...]]) -> None:
    """A table as plain text on stdout, without rich (it costs `gymlab presets` a third of its start-up):
    the columns aligned, the last one wrapped to the terminal's width under its own column."""
    import shutil
    import textwrap

    widths = [max(len(str(r[i])) for r in [columns, *rows]) for i in range(len(columns) - 1)]
    indent = sum(w + 2 for w in widths)
    width = max(shutil.get_terminal_size((120, 24)).columns - indent, 30)
    lines = [title]
    for row in [columns, *rows]:
        head = "".join(f"{v!s:<{w}}  " for v, w in zip(row, widths))
        last = textwrap.wrap(str(row[-1]), width) or [""]
        lines.append((head + last[0]).rstrip())
        lines += [" " * indent + more for more in last[1:]]
    try:
        typer.echo("\n".join(lines))
    except BrokenPipeError:  # `gymlab presets | head`: the reader has what it wanted (as rich's tables did)
        import os
        import sys

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # nor an error at exit's flush


def plain_text_options(command: Any) -> None:
    """Let the `str` and `bool` options of `command` (a click Group from `typer.main.get_command`) and of
    its subcommands, `--help` included, take a value that already has their type as it is: typer (0.29
    here) coerces every value, even a default None, with a pydantic TypeAdapter, and importing pydantic
    is a third of `gymlab presets`' start-up. Typer's adapter returns such a value unchanged, and any
    other value still goes to it, so nothing a command sees changes. This sets typer's private per-option
    runtime coercion; a typer without that hook is left as it is."""
    try:
        from typer._click import Context
        from typer._coercion import RuntimeParam, build_runtime_param
    except ImportError:  # pragma: no cover - a typer without pydantic coercion
        return
    known = _known_type_param_class(RuntimeParam, build_runtime_param)
    for sub in [command, *getattr(command, "commands", {}).values()]:
        params = list(getattr(sub, "params", ()))
        try:  # typer makes (and caches) the --help option when it first parses
            params.append(sub.get_help_option(Context(sub, **(getattr(sub, "context_settings", None) or {}))))
        except (AttributeError, TypeError):  # pragma: no cover - another typer: --help coerced as it does
            pass
        for param in params:
            desc = getattr(param, "type_descriptor", None)
            if (desc is not None and getattr(param, "_runtime_param", False) is None and desc.annotation in (str, bool)
                    and desc.file_annotation is None and desc.parameter_info.parser is None):
                param._runtime_param = known(parameter_info=desc.parameter_info, annotation=desc.annotation)


@functools.cache
def _known_type_param_class(base: type, build: Any) -> type:
    """typer's RuntimeParam that passes a value of its own type (str, bool) through and hands any other
    to typer's coercion."""

    class KnownTypeParam(base):
        def _coerce_value(self, value: Any, param: Any, ctx: Any) -> Any:
            if type(value) is self.annotation:
                return value
            return build(param.type_descriptor)._coerce_value(value, param=param, ctx=ctx)

    return KnownTypeParam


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
