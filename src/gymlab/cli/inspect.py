"""`gymlab evaluate`, `render` and `presets`: look at trained folders and at the presets."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from gymlab.cli._common import (
    Dir,
    Json,
    Numerics,
    Quiet,
    emit_json,
    jax_command,
    print_plain_table,
    print_table,
    status,
    user_errors,
)
from gymlab.errors import GymlabError


def evaluate(
    path: Dir,
    episodes: Annotated[int, typer.Option(min=1, help="Greedy episodes per run.")] = 100,
    seed: Annotated[int, typer.Option(min=0, max=2**63 - 1, help="Seed of the evaluation episodes.")] = 0,
    numerics: Numerics = "portable",
    quiet: Quiet = False,
    json_out: Json = False,
) -> None:
    """Greedy evaluation of every run's final parameters: a per-run table and the mean."""
    from gymlab.envs.specs import get_spec
    from gymlab.evaluation.evaluate import evaluate as run_evaluation
    from gymlab.store.files import load_yaml_config

    with status(f"evaluating {path} ({episodes} episodes per run)", quiet or json_out):
        table = run_evaluation(path, episodes=episodes, seed=seed)
    spec = get_spec(load_yaml_config(Path(path) / "config.yaml")["env"])
    table["solved"] = [spec.is_solved(m) for m in table["mean_length"]]
    mean = {"mean_length": float(table["mean_length"].mean()), "mean_return": float(table["mean_return"].mean()),
            "runs_solved": int(table["solved"].sum()), "runs": len(table)}
    if json_out:
        emit_json({"path": str(path), "episodes": episodes, "seed": seed,
                   "runs": table.to_dict(orient="records"), "mean": mean})
        return
    rows = [(str(r.run), f"{r.mean_length:.1f}", f"{r.std_length:.1f}", str(r.min_length), str(r.max_length),
             f"{r.mean_return:.1f}", "yes" if r.solved else "no") for r in table.itertuples()]
    footer = ("mean", f"{mean['mean_length']:.1f}", "", "", "", f"{mean['mean_return']:.1f}",
              f"{mean['runs_solved']}/{mean['runs']}")
    print_table(f"greedy evaluation of {path}: {episodes} episodes per run",
                ("run", "mean length", "std", "min", "max", "mean return", "solved"), rows, footer)


def render(
    path: Dir,
    out: Annotated[Path, typer.Option(metavar="FILE.gif|mp4", help="Video file to write (.gif or .mp4).",
                                      show_default=False)],
    run: Annotated[int, typer.Option(min=0, help="Which run's final parameters to show.")] = 0,
    seed: Annotated[int, typer.Option(min=0, max=2**63 - 1, help="Seed of the episode.")] = 0,
    fps: Annotated[int | None, typer.Option(min=1, help="Frames per second (default: the env's own).")] = None,
    quiet: Quiet = False,
    json_out: Json = False,
) -> None:
    """A video of one greedy episode of a trained run (needs the render extra); --json: {"path", "out",
    "run", "seed", "frames"}."""
    from gymlab.evaluation.render import render as render_video

    with status(f"rendering run {run} of {path}", quiet or json_out):
        frames = render_video(path, out, run=run, seed=seed, fps=fps)
    if json_out:
        emit_json({"path": str(path), "out": str(out), "run": run, "seed": seed, "frames": frames})
    elif not quiet:
        typer.echo(f"wrote {out} ({frames} frames)")


def presets(
    algo: Annotated[str | None, typer.Option(help="Only this algorithm.")] = None,
    env: Annotated[str | None, typer.Option(help="Only this environment.")] = None,
    preset: Annotated[str | None, typer.Option(help="Only this preset, with its values and their sources.")] = None,
    full: Annotated[bool, typer.Option("--full", help="Every value of each preset and where it comes from.")] = False,
    json_out: Json = False,
) -> None:
    """The presets, one line each (algorithm, env, preset, purpose); with --full or --preset NAME each
    preset's values and where each comes from (--json: a list, one object per preset, with its values)."""
    from gymlab.configs import presets as presets_mod

    names = [row for row in presets_mod.preset_names()
             if all(want is None or have == want for have, want in zip(row, (algo, env, preset)))]
    if not names:
        raise GymlabError(_no_preset(presets_mod.preset_names(), algo, env, preset))
    if not (full or preset or json_out):
        print_plain_table("presets (their values and sources: --full, or --preset NAME)",
                          ("algorithm", "env", "preset", "purpose"), names)
        return
    chosen = {row[:3] for row in names}
    rows = [r for r in presets_mod.list_presets() if (r["algo"], r["env"], r["preset"]) in chosen]
    if json_out:
        emit_json(rows)
        return
    for i, row in enumerate(rows):  # plain text: rich's tables would double the start-up time
        print_plain_table(("\n" if i else "") + f"{row['algo']} {row['env']}: preset {row['preset']!r}, "
                          f"{row['purpose']}", ("key", "value", "source"),
                          [(key, str(value), str(row["experiment_sources"][key]))
                           for key, value in row["experiment"].items()]
                          + [(key, str(value), str(row.get("sources", {}).get(key, "")))
                             for key, value in row["values"].items()])


def _no_preset(known: list[tuple[str, ...]], algo: str | None, env: str | None, preset: str | None) -> str:
    """Why no preset matches the filters: the first unknown name (with the nearest known), else the
    presets the algorithm and env do have."""
    from gymlab.errors import did_you_mean

    for i, (what, want) in enumerate((("algorithm", algo), ("environment", env))):
        names = sorted({row[i] for row in known})
        if want is not None and want not in names:
            return f"no presets for {what} {want!r}{did_you_mean(want, names)}"
    pair = sorted({row[2] for row in known if (algo is None or row[0] == algo) and (env is None or row[1] == env)})
    where = " for " + " on ".join(v for v in (algo, env) if v) if algo or env else ""
    if not pair:
        return f"no presets{where}"
    return f"no preset {preset!r}{where}{did_you_mean(str(preset), pair)}"


def register(app: typer.Typer) -> None:
    """Add `evaluate`, `render` and `presets` to `app`."""
    app.command("evaluate")(jax_command(evaluate))
    app.command("render")(jax_command(render))
    app.command("presets")(user_errors(presets))
