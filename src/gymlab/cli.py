"""The `gymlab` command line: train, evaluate, render, presets (plot and report are registered below).

Bad input prints `error: <one line>` on stderr and exits with status 2, without a traceback; Ctrl-C
during training saves the finished chunks and exits with status 130.
"""

from __future__ import annotations

import functools
import json
import sys
from pathlib import Path
from typing import Annotated, Any

import typer

from gymlab import _jax_setup

# Before anything imports JAX (the commands' modules do): one host device per core, the compile cache.
_jax_setup.configure()

try:  # typer >= 0.20 vendors click; older versions depend on it
    from typer import TyperException as _UsageError
except ImportError:  # pragma: no cover
    from click import ClickException as _UsageError

import gymlab
from gymlab.errors import GymlabError

app = typer.Typer(
    name="gymlab",
    help="Multi-seed REINFORCE and DQN baselines on CartPole and Acrobot, compiled with JAX.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130

Quiet = Annotated[bool, typer.Option("--quiet", "-q", help="No progress bars or status lines.")]
Json = Annotated[bool, typer.Option("--json", help="Print a machine-readable JSON summary on stdout.")]
Dir = Annotated[Path, typer.Argument(help="A results folder written by `gymlab train`.", show_default=False)]


def _error(message: str) -> None:
    """Print `error: <first line of message>` on stderr."""
    lines = str(message).strip().splitlines()
    typer.echo(f"error: {lines[0] if lines else 'unknown error'}", err=True)


def _user_errors(command):
    """Turn gymlab errors, config ValueErrors and OS errors into one line on stderr and exit 2."""

    @functools.wraps(command)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        from gymlab.experiments.errors import TrainingInterrupted

        try:
            return command(*args, **kwargs)
        except TrainingInterrupted as e:
            _error(str(e))
            raise typer.Exit(EXIT_INTERRUPTED) from None
        except KeyboardInterrupt:  # before anything was finished (e.g. while compiling)
            _error("interrupted; nothing new was finished")
            raise typer.Exit(EXIT_INTERRUPTED) from None
        except (GymlabError, ValueError, OSError) as e:
            _error(str(e) or type(e).__name__)
            raise typer.Exit(EXIT_BAD_INPUT) from None

    return wrapper


def _version(value: bool) -> None:
    if value:
        typer.echo(f"gymlab {gymlab.__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[bool, typer.Option("--version", callback=_version, is_eager=True,
                                          help="Print the version and exit.")] = False,
) -> None:
    """Multi-seed REINFORCE and DQN baselines on CartPole and Acrobot, compiled with JAX."""


def _emit_json(obj: Any) -> None:
    """`obj` as JSON on stdout (NaN and infinities as null)."""
    from gymlab.experiments._io import json_safe

    typer.echo(json.dumps(json_safe(obj), indent=2))


@app.command()
@_user_errors
def train(
    algo: Annotated[str, typer.Argument(help="Algorithm: reinforce or dqn.", show_default=False)],
    env: Annotated[str, typer.Argument(help="Environment id: CartPole-v0, CartPole-v1, Acrobot-v1, or gymnasium:<id> (any Gymnasium env with a Box observation and Discrete actions, stepped in a host loop).",
                                       show_default=False)],
    preset: Annotated[str | None, typer.Option(help="Named preset of values (see `gymlab presets`).")] = None,
    config: Annotated[Path | None, typer.Option("--config", metavar="FILE.yaml",
                                                help="YAML file of values; wins over the preset.")] = None,
    set_: Annotated[list[str] | None, typer.Option("--set", metavar="KEY=VALUE",
                                                   help="One value (repeatable), e.g. lr=1e-3 or runs=4; "
                                                        "wins over the config file.")] = None,
    runs: Annotated[str | None, typer.Option(metavar="N", help="Independent runs (same as --set runs=N).")] = None,
    episodes: Annotated[str | None, typer.Option(metavar="N", help="Episodes per run.")] = None,
    seed: Annotated[str | None, typer.Option(metavar="S", help="Experiment seed; run i uses (S, i).")] = None,
    out: Annotated[Path | None, typer.Option(help="Results folder (default: results/ALGO-ENV-PRESET). "
                                                  "Rerunning the same command on it resumes.")] = None,
    print_config: Annotated[bool, typer.Option("--print-config",
                                               help="Print the resolved config as YAML and exit.")] = False,
    quiet: Quiet = False,
    json_out: Json = False,
) -> None:
    """Train ALGO on ENV for several runs; results, checkpoints and resume in --out."""
    from gymlab.experiments import _io, results, runner
    from gymlab.experiments.config import parse_set, resolve_config

    overrides = parse_set(set_ or [])
    overrides += [(k, v) for k, v in (("runs", runs), ("episodes", episodes), ("seed", seed)) if v is not None]
    exp_config = resolve_config(algo, env, preset=preset, config_file=config, overrides=overrides)
    if print_config:
        typer.echo(_io.dump_yaml(exp_config), nl=False)
        return
    out = out or Path("results") / f"{algo}-{env}-{exp_config['preset']}"
    before = runner.folder_status(out)
    runner.run_experiment(exp_config, out, progress=not json_out, quiet=quiet)
    if json_out:
        res = results.load(out)
        _emit_json({"out": str(out), "already_complete": before == "complete", "resumed": before == "partial",
                    "metadata": res.metadata, "summary": res.summary})


@app.command()
@_user_errors
def evaluate(
    path: Dir,
    episodes: Annotated[int, typer.Option(min=1, help="Greedy episodes per run.")] = 100,
    seed: Annotated[int, typer.Option(help="Seed of the evaluation episodes.")] = 0,
    quiet: Quiet = False,
    json_out: Json = False,
) -> None:
    """Greedy evaluation of every run's final parameters: a per-run table and the mean."""
    from gymlab.envs.specs import get_spec
    from gymlab.experiments.evaluate import evaluate as run_evaluation

    with _status(f"evaluating {path} ({episodes} episodes per run)", quiet or json_out):
        table = run_evaluation(path, episodes=episodes, seed=seed)
    spec = get_spec(_config_env(path))
    table["solved"] = [spec.is_solved(m) for m in table["mean_length"]]
    mean = {"mean_length": float(table["mean_length"].mean()), "mean_return": float(table["mean_return"].mean()),
            "runs_solved": int(table["solved"].sum()), "runs": len(table)}
    if json_out:
        _emit_json({"path": str(path), "episodes": episodes, "seed": seed,
                    "runs": table.to_dict(orient="records"), "mean": mean})
        return
    _print_table(table, mean, f"greedy evaluation of {path}: {episodes} episodes per run")


@app.command()
@_user_errors
def render(
    path: Dir,
    out: Annotated[Path, typer.Option(metavar="FILE.gif|mp4", help="Video file to write (.gif or .mp4).",
                                      show_default=False)],
    run: Annotated[int, typer.Option(min=0, help="Which run's final parameters to show.")] = 0,
    seed: Annotated[int, typer.Option(help="Seed of the episode.")] = 0,
    fps: Annotated[int | None, typer.Option(min=1, help="Frames per second (default: the env's own).")] = None,
    quiet: Quiet = False,
) -> None:
    """A video of one greedy episode of a trained run (needs the render extra)."""
    from gymlab.experiments.render import render as render_video

    with _status(f"rendering run {run} of {path}", quiet):
        frames = render_video(path, out, run=run, seed=seed, fps=fps)
    if not quiet:
        typer.echo(f"wrote {out} ({frames} frames)")


@app.command()
@_user_errors
def presets(
    algo: Annotated[str | None, typer.Option(help="Only this algorithm.")] = None,
    env: Annotated[str | None, typer.Option(help="Only this environment.")] = None,
    json_out: Json = False,
) -> None:
    """The presets with their values and where each value comes from."""
    from gymlab.experiments import presets as presets_mod

    rows = [r for r in presets_mod.list_presets()
            if (algo is None or r["algo"] == algo) and (env is None or r["env"] == env)]
    if json_out:
        _emit_json(rows)
        return
    _print_presets(rows)


@app.command()
@_user_errors
def reproduce(
    out: Annotated[Path, typer.Option(help="Folder for all experiments, figures and the report; "
                                           "rerunning the same command on it resumes.")] = Path("results"),
    runs: Annotated[int, typer.Option(min=1, help="Runs per study experiment.")] = 20,
    ablation_runs: Annotated[int, typer.Option(min=0, help="Runs per ablation variant (0: no ablation).")] = 5,
    episodes: Annotated[int | None, typer.Option(min=1, help="Cap every episode budget (for a quick look).")] = None,
    seed: Annotated[int, typer.Option(min=0, help="Experiment seed; run i uses (S, i).")] = 0,
    quiet: Quiet = False,
) -> None:
    """The whole study: 4 experiments x RUNS runs, the ablation, the figures and the report."""
    from gymlab.experiments.reproduce import reproduce as run_reproduction

    made = run_reproduction(out, runs=runs, ablation_runs=ablation_runs, seed=seed, episodes=episodes,
                            ablations=ablation_runs > 0, quiet=quiet)
    typer.echo(f"report: {made['report_md']}\nreport: {made['report_html']}\nfigures: {made['figures']}")


from gymlab.experiments.validate import register as _register_validate  # noqa: E402
from gymlab.report.commands import register as _register_report  # noqa: E402  (plot, report)
from gymlab.sweep_cli import register as _register_sweep  # noqa: E402

_register_report(app)
_register_validate(app)
_register_sweep(app)


def _config_env(path: Path) -> str:
    """The env id of a results folder."""
    from gymlab.experiments.config import load_yaml_config

    return load_yaml_config(Path(path) / "config.yaml")["env"]


class _status:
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


def _print_table(table, mean: dict, title: str) -> None:
    """The per-run evaluation table and its mean row."""
    from rich.console import Console
    from rich.table import Table

    t = Table(title=title)
    for col in ("run", "mean length", "std", "min", "max", "mean return", "solved"):
        t.add_column(col, justify="right")
    for row in table.itertuples():
        t.add_row(str(row.run), f"{row.mean_length:.1f}", f"{row.std_length:.1f}", str(row.min_length),
                  str(row.max_length), f"{row.mean_return:.1f}", "yes" if row.solved else "no")
    t.add_section()
    t.add_row("mean", f"{mean['mean_length']:.1f}", "", "", "", f"{mean['mean_return']:.1f}",
              f"{mean['runs_solved']}/{mean['runs']}")
    Console().print(t)


def _print_presets(rows: list[dict]) -> None:
    """One table per preset: field, value, source."""
    from rich.console import Console
    from rich.table import Table

    console = Console()
    for row in rows:
        t = Table(title=f"{row['algo']} {row['env']}: preset {row['preset']!r}", title_justify="left")
        for col in ("key", "value", "source"):
            t.add_column(col)
        for key, value in row["values"].items():
            t.add_row(key, str(value), str(row.get("sources", {}).get(key, "")))
        console.print(t)


def main(argv: list[str] | None = None) -> None:
    """Entry point of the `gymlab` script: the Typer app with one-line usage errors."""
    command = typer.main.get_command(app)
    try:
        code = command.main(args=argv, prog_name="gymlab", standalone_mode=False)
    except _UsageError as e:
        _error(e.format_message())
        sys.exit(getattr(e, "exit_code", EXIT_BAD_INPUT) or EXIT_BAD_INPUT)
    except typer.Abort:
        sys.exit(EXIT_INTERRUPTED)
    sys.exit(code if isinstance(code, int) else 0)


__all__ = ["app", "main"]
