"""The `plot` and `report` commands, added to the gymlab Typer app by `register(app)`.

Bad input (a missing or empty folder, a damaged file, a bad option) prints `error: <one line>` on stderr
and exits with status 2, without a traceback.
"""

from __future__ import annotations

from enum import Enum
from pathlib import Path
from typing import Annotated

import typer

from gymlab.errors import GymlabError

EXIT_BAD_INPUT = 2  # as every gymlab command (cli.py)


class Band(str, Enum):
    """Band around the mean learning curve."""

    std = "std"
    se = "se"
    ci = "ci"


Dirs = Annotated[list[Path], typer.Argument(help="Results folders; several make a comparison.", metavar="DIR...",
                                            show_default=False)]
BandOpt = Annotated[Band, typer.Option(help="Band: ±1 std over runs, ±1 standard error, or 95% CI of the mean.")]


def _fail(exc: Exception) -> typer.Exit:
    """Print the error in one line; the exit to raise."""
    text = str(exc).strip().splitlines()
    typer.echo(f"error: {text[0] if text else type(exc).__name__}", err=True)
    return typer.Exit(EXIT_BAD_INPUT)


def plot(dirs: Dirs, out: Annotated[Path, typer.Option(help="Folder for the figures.")] = Path("figures"),
         band: BandOpt = Band.std) -> None:
    """Learning-curve figures (PNG and PDF) of results folders, as the study draws them."""
    from gymlab.plots.figures import plot_folders

    try:
        paths = plot_folders(dirs, out, band.value)
    except (GymlabError, OSError) as exc:  # OSError: the output folder cannot be written
        raise _fail(exc) from None
    for p in paths:
        typer.echo(str(p))


def report(dirs: Dirs, out: Annotated[Path, typer.Option(help="Folder for the report.")] = Path("report"),
           ablation: Annotated[list[Path] | None, typer.Option(help="An ablation variant folder (repeatable).")] = None,
           command: Annotated[str | None, typer.Option(help="The command that reproduces the results.")] = None,
           band: BandOpt = Band.std) -> None:
    """report.md and a self-contained report.html: gymlab's numbers beside the study's."""
    from gymlab.report.build import write_report

    try:
        md, page = write_report(dirs, out, ablation_dirs=ablation or (), command=command, band=band.value)
    except (GymlabError, OSError) as exc:  # OSError: the output folder cannot be written
        raise _fail(exc) from None
    typer.echo(f"{md}\n{page}")


def register(app: typer.Typer) -> None:
    """Add the `plot` and `report` commands to `app`."""
    app.command("plot")(plot)
    app.command("report")(report)
