"""`gymlab validate`: one preset on gymlab's compiled env and on the real Gymnasium env (or the PyTorch
reference); do they agree?"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from gymlab.cli._common import emit_json, jax_command


def validate(
    algo: Annotated[str, typer.Argument(help="Algorithm: reinforce or dqn.")] = "reinforce",
    env: Annotated[str, typer.Option(help="A gymlab env id; its gymnasium: twin is the other side.")] = "Acrobot-v1",
    preset: Annotated[str, typer.Option(help="Preset of both sides.")] = "study",
    runs: Annotated[int, typer.Option(min=2, help="Runs per side.")] = 8,
    episodes: Annotated[int, typer.Option(min=1, help="Episodes per run.")] = 500,
    seed: Annotated[int, typer.Option(min=0, max=2**63 - 1, help="Experiment seed of both sides.")] = 0,
    out: Annotated[Path | None, typer.Option(help="Folder (default results/validate-ALGO-ENV-PRESET).")] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress bars.")] = False,
    json_out: Annotated[bool, typer.Option("--json", help="Print validation.json on stdout.")] = False,
    reference: Annotated[str | None, typer.Option(
        help="pytorch: compare with the PyTorch reference (needs gymlab[reference]) instead.")] = None,
    reference_runs: Annotated[int | None, typer.Option(min=2, help="Runs of the reference (default --runs).")] = None,
    workers: Annotated[int, typer.Option(min=1, help="Processes training the reference's runs.")] = 2,
) -> None:
    """Train a preset on gymlab's compiled ENV and on gymnasium:ENV (or the PyTorch reference); do the
    outcomes agree?"""
    from gymlab.experiments.validate import validate as run_validation

    report = run_validation(algo, env, preset, runs, episodes, seed, out=out, quiet=quiet or json_out,
                            reference=reference, reference_runs=reference_runs, workers=workers)
    if json_out:
        emit_json(report)
    else:
        typer.echo(report["verdict"])


def register(app: typer.Typer) -> None:
    """Add `validate` to `app`."""
    app.command("validate")(jax_command(validate))
