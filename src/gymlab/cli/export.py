"""`gymlab export`: a finished results folder as TensorBoard events."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from gymlab.cli._common import Dir, Json, Quiet, emit_json, user_errors


def export(
    folder: Dir,
    tensorboard: Annotated[Path, typer.Option(metavar="OUT", help="Folder for the TensorBoard runs "
                                                                  "(OUT/run_000, ...); extra: gymlab[tensorboard].")],
    quiet: Quiet = False,
    json_out: Json = False,
) -> None:
    """Write every run of a finished results folder as one TensorBoard run (`tensorboard --logdir OUT`);
    prints OUT (--json: {"path", "tensorboard"})."""
    from gymlab.experiments.tensorboard import export_tensorboard

    written = export_tensorboard(folder, tensorboard)
    if json_out:
        emit_json({"path": str(folder), "tensorboard": str(written)})
    elif not quiet:
        typer.echo(str(written))


def register(app: typer.Typer) -> None:
    """Add `export` to `app`."""
    app.command("export")(user_errors(export))
