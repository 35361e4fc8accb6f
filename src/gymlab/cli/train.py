"""`gymlab train`: one experiment into a results folder, ending with the table of its summary.json."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from gymlab.cli._common import (
    ALGORITHM_CHOICES,
    Address,
    Backend,
    CpusPerUnit,
    Json,
    Numerics,
    Quiet,
    StorageUri,
    emit_json,
    jax_command,
    print_table,
)


def train(
    algo: Annotated[str, typer.Argument(help=f"Algorithm: {ALGORITHM_CHOICES}.", show_default=False)],
    env: Annotated[str, typer.Argument(help="Environment id: CartPole-v0, CartPole-v1, Acrobot-v1, or gymnasium:<id> "
                                            "(any Gymnasium env with a Box observation and Discrete actions, "
                                            "stepped in a host loop).",
                                       show_default=False)],
    preset: Annotated[str | None, typer.Option(help="Named preset of values (see `gymlab presets`).")] = None,
    config: Annotated[Path | None, typer.Option("--config", metavar="FILE.yaml",
                                                help="YAML file of values; wins over the preset.")] = None,
    set_: Annotated[list[str] | None, typer.Option("--set", metavar="KEY=VALUE",
                                                   help="One value in YAML (repeatable), e.g. lr=1e-3, runs=4 or "
                                                        "hidden=[128,128]; wins over the config file.")] = None,
    runs: Annotated[str | None, typer.Option(metavar="N", help="Independent runs (same as --set runs=N).")] = None,
    episodes: Annotated[str | None, typer.Option(metavar="N", help="Episodes per run.")] = None,
    seed: Annotated[str | None, typer.Option(metavar="S", help="Experiment seed; run i uses (S, i).")] = None,
    out: Annotated[Path | None, typer.Option(help="Results folder (default: results/ALGO-ENV-PRESET). "
                                                  "Rerunning the same command on it resumes.")] = None,
    print_config: Annotated[bool, typer.Option("--print-config",
                                               help="Print the resolved config as YAML and exit.")] = False,
    backend: Backend = "local",
    address: Address = None,
    num_cpus_per_unit: CpusPerUnit = 1,
    storage: StorageUri = None,
    tensorboard: Annotated[Path | None, typer.Option(metavar="DIR", help="Also write every run's scalars "
                                                     "as TensorBoard events to DIR "
                                                     "(extra: gymlab[tensorboard]).")] = None,
    numerics: Numerics = "portable",
    quiet: Quiet = False,
    json_out: Json = False,
) -> None:
    """Train ALGO on ENV for several runs; results, checkpoints and resume in --out; then the result table."""
    from gymlab.backends import local
    from gymlab.configs.experiment import parse_set, resolve_config
    from gymlab.experiments import runner
    from gymlab.store import files as _io
    from gymlab.store import results

    overrides = parse_set(set_ or [])
    overrides += [(k, v) for k, v in (("runs", runs), ("episodes", episodes), ("seed", seed)) if v is not None]
    exp_config = resolve_config(algo, env, preset=preset, config_file=config, overrides=overrides)
    if print_config:
        typer.echo(_io.dump_yaml(exp_config.to_dict()), nl=False)
        return
    out = out or Path("results") / f"{algo}-{env}-{exp_config.preset}"
    before = runner.folder_status(out)
    if before == "complete" and _saved_episodes(out) != exp_config.episodes:
        before = "partial"  # a larger budget continues the complete folder
    with local.open_backend(backend, address, num_cpus_per_unit, quiet=quiet, storage=storage) as where:
        runner.run_experiment(exp_config, out, progress=not json_out, quiet=quiet, tensorboard=tensorboard,
                              backend=where)
    _, metadata, summary = results.load_json_files(out)  # the records are not needed (nor pandas)
    if json_out:
        emit_json({"out": str(out), "already_complete": before == "complete", "resumed": before == "partial",
                   "metadata": metadata, "summary": summary, "result": result_rows(summary)})
    elif not quiet:
        rows = [(k, v) for k, v in result_rows(summary).items()]
        print_table(f"result of {out} ({summary.get('runs')} runs x {summary.get('episodes')} episodes)",
                    ("", "value"), rows)


def _saved_episodes(out: Path) -> Any:
    """The episode budget in `out`'s config.yaml (None if unreadable: the runner reports that)."""
    from gymlab.store.files import load_yaml_config

    try:
        return load_yaml_config(out / "config.yaml").get("episodes")
    except (OSError, ValueError):
        return None


def result_rows(summary: dict[str, Any]) -> dict[str, str]:
    """The headline numbers of a summary.json, as the table shows them (label -> text)."""
    conv, solve = summary.get("converged") or {}, summary.get("solve") or {}
    window = summary.get("window")
    pct = f"{100 * conv['confidence']:.0f}%" if conv.get("confidence") is not None else "95%"
    median = solve.get("median")
    to_solve = "never (no run solved)" if median is None else (
        f"median {_decimals(median, 0)} [IQR {_decimals(solve.get('q25'), 0)}, {_decimals(solve.get('q75'), 0)}]")
    return {
        f"converged length (mean of the last {window} episodes)":
            f"{_decimals(conv.get('mean'))} ± {_decimals(conv.get('std'))}",
        f"{pct} CI of the mean (bootstrap)": f"[{_decimals(conv.get('ci_low'))}, {_decimals(conv.get('ci_high'))}]",
        "runs solved": f"{solve.get('n_solved', 0)}/{solve.get('n_runs', summary.get('runs', 0))}",
        "episodes to solve": to_solve,
    }


def _decimals(value: Any, digits: int = 2) -> str:
    """A number with `digits` decimals; n/a for null (NaN) and inf as such."""
    if value is None:
        return "n/a"
    return f"{float(value):.{digits}f}"


def register(app: typer.Typer) -> None:
    """Add `train` to `app`."""
    app.command("train")(jax_command(train))
