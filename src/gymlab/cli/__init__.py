"""The `gymlab` command line, the top layer: one module per command group, the only code importing typer.

    train.py    train                      inspect.py  evaluate, render, presets
    report.py   plot, report               validate.py validate, faithfulness
    sweep.py    sweep                      reproduce.py  reproduce
    export.py   export (TensorBoard)

Importing it imports no JAX (`gymlab --help` and `gymlab presets` start fast); commands that compute
set up JAX first (`_common.jax_command`). Errors: see `_common`.
"""

from __future__ import annotations

import shlex
import sys
from typing import Annotated

import typer

from gymlab import _jax_setup

# Before anything imports JAX: one host device per core (an environment variable; JAX is not imported).
_jax_setup.set_host_devices()

try:  # typer >= 0.20 vendors click; older versions depend on it
    from typer import TyperException as _UsageError
except ImportError:  # pragma: no cover
    from click import ClickException as _UsageError

import gymlab  # noqa: E402
from gymlab.cli import export, inspect, report, reproduce, sweep, train, validate  # noqa: E402
from gymlab.cli._common import (  # noqa: E402
    EXIT_BAD_INPUT,
    EXIT_INTERRUPTED,
    error,
    option_without_value,
    plain_text_options,
    usage_line,
)
from gymlab.store.metadata import recording_command  # noqa: E402

app = typer.Typer(
    name="gymlab",
    help="Multi-seed REINFORCE, DQN and PPO baselines on CartPole and Acrobot, compiled with JAX.",
    no_args_is_help=True,
    add_completion=False,
    rich_markup_mode=None,  # plain help: rich's formatter alone doubles the start-up time
    pretty_exceptions_enable=False,
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"gymlab {gymlab.__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[bool, typer.Option("--version", callback=_version, is_eager=True,
                                          help="Print the version and exit.")] = False,
) -> None:
    """Multi-seed REINFORCE, DQN and PPO baselines on CartPole and Acrobot, compiled with JAX."""


for _group in (train, sweep, inspect, reproduce, report, validate, export):
    _group.register(app)


def main(argv: list[str] | None = None) -> None:
    """Entry point of the `gymlab` script: the Typer app with one-line usage errors; the folders it writes
    record the command as typed."""
    args = sys.argv[1:] if argv is None else list(argv)
    command = typer.main.get_command(app)
    plain_text_options(command)  # `gymlab presets` without importing pydantic
    missing = option_without_value(command, args)
    if missing is not None:
        error(missing)
        sys.exit(EXIT_BAD_INPUT)
    try:
        with recording_command(shlex.join(["gymlab", *args])):
            code = command.main(args=args, prog_name="gymlab", standalone_mode=False)
    except _UsageError as e:
        error(usage_line(e, args))
        sys.exit(getattr(e, "exit_code", EXIT_BAD_INPUT) or EXIT_BAD_INPUT)
    except typer.Abort:
        sys.exit(EXIT_INTERRUPTED)
    sys.exit(code if isinstance(code, int) else 0)


__all__ = ["app", "main"]
