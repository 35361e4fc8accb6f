"""`gymlab plot` and `gymlab report`: figures and the report of saved results folders."""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from gymlab.cli._common import Json, Quiet, emit_json, user_errors


class Band(StrEnum):
    """Band around the mean learning curve."""

    std = "std"
    se = "se"
    ci = "ci"


Dirs = Annotated[list[Path], typer.Argument(help="Results folders; several make a comparison.", metavar="DIR...",
                                            show_default=False)]
BandOpt = Annotated[Band, typer.Option(help="Band: ±1 std over runs, ±1 standard error, or 95% CI of the mean.")]


def plot(dirs: Dirs, out: Annotated[Path, typer.Option(help="Folder for the figures.")] = Path("figures"),
         band: BandOpt = Band.std, quiet: Quiet = False, json_out: Json = False) -> None:
    """Learning-curve figures (PNG and PDF) of results folders, as the study draws them; prints the files
    written and, on stderr, a line for each figure left out as empty (--json: {"out", "figures", "left_out"})."""
    from gymlab.plots.figures import plot_folders

    left_out: list[str] = []
    figures = plot_folders(dirs, out, band.value, left_out)
    for line in left_out if not quiet else ():
        typer.echo(line, err=True)
    if json_out:
        emit_json({"out": str(out), "figures": [str(p) for p in figures], "left_out": left_out})
    elif not quiet:
        for p in figures:
            typer.echo(str(p))


def report(dirs: Dirs, out: Annotated[Path, typer.Option(help="Folder for the report.")] = Path("report"),
           ablation: Annotated[list[Path] | None, typer.Option(help="An ablation variant folder (repeatable).")] = None,
           command: Annotated[str | None, typer.Option(help="The command that reproduces the results.")] = None,
           band: BandOpt = Band.std,
           faithfulness: Annotated[Path | None, typer.Option(metavar="FILE", help="A faithfulness.json (`gymlab "
                                                             "faithfulness`) to add as a section.")] = None,
           quiet: Quiet = False, json_out: Json = False) -> None:
    """report.md and a self-contained report.html: gymlab's numbers beside the study's; prints the two
    files (--json: {"out", "report_md", "report_html"})."""
    from gymlab.errors import GymlabError
    from gymlab.report.build import write_report

    if faithfulness is not None and not faithfulness.is_file():
        raise GymlabError(f"{faithfulness}: no such faithfulness record")
    md, page = write_report(dirs, out, ablation_dirs=ablation or (), command=command, band=band.value,
                            faithfulness=faithfulness)
    if json_out:
        emit_json({"out": str(out), "report_md": str(md), "report_html": str(page)})
    elif not quiet:
        typer.echo(f"{md}\n{page}")


def register(app: typer.Typer) -> None:
    """Add `plot` and `report` to `app`."""
    app.command("plot")(user_errors(plot))
    app.command("report")(user_errors(report))
