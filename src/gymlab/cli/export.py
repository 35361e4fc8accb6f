"""`gymlab export`: a finished results folder as TensorBoard events."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from gymlab.cli._common import Dir, user_errors


def export(
    folder: Dir,
    tensorboard: Annotated[Path, typer.Option(metavar="OUT", help="Folder for the TensorBoard runs "
                                                                  "(OUT/run_000, ...); extra: gymlab[tensorboard].")],
) -> None:
    """Write every run of a finished results folder as one TensorBoard run (`tensorboard --logdir OUT`)."""
    from gymlab.experiments.tensorboard import export_tensorboard

    typer.echo(str(export_tensorboard(folder, tensorboard)))


def register(app: typer.Typer) -> None:
    """Add `export` to `app`."""
    app.command("export")(user_errors(export))
