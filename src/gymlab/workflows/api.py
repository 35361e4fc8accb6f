"""The Python API: train, sweep, load and reproduce from a script or a notebook.

    import gymlab
    res = gymlab.train("dqn", "CartPole-v0", preset="tuned", runs=5, episodes=300, lr=1e-3, hidden=(128, 128))
    res.summary                  # converged mean length ± std, CI, runs solved, episodes to solve
    res.curves()                 # per episode: mean/std/count over runs of length and return (DataFrame)
    res.plot()                   # the study's figure, a matplotlib Figure, saved in res.path/figures/
    res.evaluate(episodes=100)   # greedy evaluation of every run's final parameters
    gymlab.load(res.path)        # the same Results from the folder
    sw = gymlab.sweep("dqn", "CartPole-v0", grid={"lr": [1e-4, 5e-4, 1e-3]}, runs=10, episodes=300, confirm=2)
    sw.ranking["cells"]; sw.rows; sw.best; sw.cell(sw.best).plot()   # a Sweep; each cell a Results

Everything goes through the same runner, folders and checks as the `gymlab` command line. Bad input
raises `gymlab.GymlabError` whose message is the one line the CLI prints after `error:`.
"""

from __future__ import annotations

import contextlib
import dataclasses
import re
import time
from collections.abc import Iterator, Mapping, Sequence
from os import PathLike
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gymlab.errors import GymlabError
from gymlab.store import results as results_mod
from gymlab.store import sweep_folder
from gymlab.store.metadata import records_call

if TYPE_CHECKING:
    from matplotlib.figure import Figure

DEFAULT_ROOT = Path("runs")


@contextlib.contextmanager
def user_errors() -> Iterator[None]:
    """Re-raise the errors the CLI reports as `error: ...` (config ValueErrors, OSErrors) as GymlabError
    with the same one-line message; GymlabErrors pass unchanged."""
    from gymlab.errors import first_line

    try:
        yield
    except GymlabError:
        raise
    except (ValueError, OSError) as e:
        raise GymlabError(first_line(e)) from None


@dataclasses.dataclass(frozen=True)
class Results(results_mod.Results):
    """One results folder: `config`, `metadata`, `records` (DataFrame, one row per run and episode),
    `summary`, `path`; `curves()`, `evaluate()` and `plot()`."""

    def plot(self, *others: results_mod.Results, labels: Sequence[str] | None = None, band: str = "std",
             title: str = "", out: str | PathLike | None = None) -> Figure:
        """The study's figure (episode vs. cumulative steps; mean episode length with a band: "std",
        "se" or "ci") of these results and `others` (same environment) overlaid, as a matplotlib Figure
        (Jupyter shows it), saved as PNG and PDF in `out` (default: this folder's figures/) and named
        curves_<algo>_<env>_<folder>.png/.pdf, as `gymlab plot` names a folder's figure (with `others`,
        their algorithms and folders are added: curves_dqn_reinforce_CartPole-v0_<folder>_vs_<other>)."""
        from gymlab.plots import common, curves, figures

        with user_errors():
            experiments = [self, *others]
            names = list(labels) if labels is not None else _labels(experiments)
            if len(names) != len(experiments):
                raise ValueError(f"labels: {len(names)} given for {len(experiments)} results")
            if any(e.path is None for e in experiments):
                raise ValueError("results without a folder (path) cannot be plotted: plot gymlab.load(FOLDER)")
            title = title or (figures.curves_title(self) if not others else "")
            fig = curves.curves_figure(list(zip(names, experiments)), band, title)
            folder = Path(out) if out is not None else self.path / "figures"
            if folder.exists() and not folder.is_dir():
                raise ValueError(f"{folder}: not a folder (out= names the folder for the figures)")
            common.save_figure(fig, folder / figures.curves_stem(experiments))
            return fig

    def evaluate(self, episodes: int = 100, seed: int = 0):
        """Greedy evaluation of every run's final parameters over `episodes` episodes: one row per run
        (mean/std/min/max length, mean return)."""
        from gymlab.evaluation import evaluate

        _configure_jax()
        if self.path is None:
            raise GymlabError("these results have no folder (path) to evaluate")
        with user_errors():
            return evaluate.evaluate(self.path, episodes=episodes, seed=seed)


def _labels(experiments: list[results_mod.Results]) -> list[str]:
    """"DQN" for one; "DQN tuned", "DQN study" for presets that tell them apart; else what differs."""
    from gymlab.store.labels import difference_labels, display_name

    names = [f"{display_name(e.algo)} {e.config.get('preset', '')}".strip() for e in experiments]
    if len(experiments) == 1:
        return [display_name(experiments[0].algo)]
    return names if len(set(names)) == len(names) else difference_labels(experiments)


@records_call
def train(
    algo: str,
    env: str,
    *,
    preset: str | None = None,
    runs: int = 20,
    episodes: int | None = None,
    seed: int = 0,
    out: str | PathLike | None = None,
    quiet: bool = False,
    tensorboard: str | PathLike | None = None,
    numerics: str | None = None,
    **overrides: Any,
) -> Results:
    """Train `algo` on `env` for `runs` independent runs, as `gymlab train` does; the folder's Results.

    Args:
        algo: "reinforce", "dqn" or "ppo" (`gymlab.agents.ALGORITHMS`).
        env: "CartPole-v0", "CartPole-v1", "Acrobot-v1", or "gymnasium:<id>" (a Gymnasium env with a
            Box observation and Discrete actions, stepped in a host loop).
        preset: named values (`gymlab presets`); None is "study", the study's hyperparameters (the Config
            defaults where the pair has no study preset, as PPO).
        runs: independent runs; run i uses the key (seed, i) alone.
        episodes: episodes per run; None keeps the preset's budget (1000 if it has none).
        seed: the experiment seed.
        out: the results folder. None makes a new one, ./runs/<algo>-<env>-<YYYYmmdd-HHMMSS>. An
            existing folder of the same experiment resumes (or is returned as it is if complete); with
            a larger `episodes` a complete one is continued, bit-identical to that budget from the start.
        quiet: no progress bar or status lines (the bar shows in a terminal and in Jupyter).
        tensorboard: a folder for TensorBoard event files (run_000, ... one per run), written after
            every chunk of episodes; needs the `tensorboard` extra.
        numerics: "portable" (the same bits on any x86-64 CPU) or "fast" (XLA's defaults for this CPU);
            None is the level this process's JAX runs with, "portable" where gymlab starts JAX. XLA
            reads it when JAX starts, so one process has one level (docs/explanation/determinism.md).
        **overrides: config values as Python values, winning over the preset: lr=1e-3,
            hidden=(128, 128), chunk_episodes=25, ... (`gymlab presets` lists the keys).

    Raises:
        GymlabError: bad input (unknown algorithm, environment, preset or key, a value out of range, a
            folder of another experiment), with the CLI's one-line message; nothing written is lost.
    """
    from gymlab.configs.experiment import resolve_config
    from gymlab.experiments.runner import run_experiment

    _configure_jax(numerics)  # before resolving the config imports the agents, and so JAX
    values = {"runs": runs, "seed": seed} | ({"episodes": episodes} if episodes is not None else {})
    pairs = [(key, _from_numpy(value)) for key, value in (overrides | values).items()]
    with user_errors():
        exp_config = resolve_config(algo, env, preset=preset, overrides=pairs)
        folder = Path(out) if out is not None else _new_folder(algo, env)
        run_experiment(exp_config, folder, progress=not quiet, quiet=quiet, tensorboard=tensorboard)
    return load(folder)


def load(path: str | PathLike) -> Results:
    """The complete results folder at `path` (as `train` returns it); GymlabError if missing,
    unfinished or damaged. Does not import JAX."""
    with user_errors():
        base = results_mod.load(path)
    return Results(**{f.name: getattr(base, f.name) for f in dataclasses.fields(base)})


class Sweep(sweep_folder.Sweep):
    """What `sweep` made: the sweep folder `path`, its resolved `spec` (sweep.yaml), its `rows` (what
    sweep.parquet holds: one row per cell and run, both phases) and its `ranking` (what ranking.json
    holds: "cells" best first, each with its scores and rank, and "confirm", the confirm phase or None);
    `cells` are the cells' names, `cell(name)` is a cell's Results. The Python API's subclass of
    `store.sweep_folder.Sweep`, as `Results` is of `store.results.Results`."""

    @property
    def best(self) -> str:
        """The best cell: confirmed on fresh runs when the sweep had a confirm phase, else ranked first."""
        confirm = self.ranking.get("confirm")
        return confirm["confirmed_best"] if confirm else self.ranking["cells"][0]["cell"]

    def cell(self, name: str | None = None, *, confirm: bool = False) -> Results:
        """The Results of cell `name` (default: `best`): its search runs, or with `confirm` its confirm
        runs (fresh run keys; only for the cells the confirm phase re-trained)."""
        name = self.best if name is None else name
        phase = "confirm" if confirm else "search"
        trained = self.cells if phase == "search" else [c["cell"] for c in (self.ranking.get("confirm") or {})
                                                        .get("cells", [])]
        if name not in trained:
            raise GymlabError(f"no {phase} cell {name!r} in {self.path}; known: {', '.join(trained) or 'none'}")
        return load(self.cell_dir(name, phase))


@records_call
def sweep(
    algo: str,
    env: str,
    out: str | PathLike | None = None,
    *,
    grid: Mapping[str | tuple[str, ...], Sequence[Any]] | None = None,
    random: int = 0,
    space: Mapping[str, str | tuple] | None = None,
    preset: str | None = None,
    runs: int | None = None,
    episodes: int | None = None,
    seed: int | None = None,
    confirm: int = 0,
    halving: int = 0,
    rungs: int | None = None,
    rank_by: str | None = None,
    yes: bool = False,
    backend: str = "local",
    address: str | None = None,
    num_cpus_per_unit: int = 1,
    storage: str | None = None,
    quiet: bool = False,
    numerics: str | None = None,
    **overrides: Any,
) -> Sweep:
    """Train every cell of a grid or seeded random search and rank the cells, as `gymlab sweep` does.

    Every cell trains on the same run keys (common random numbers), cells that differ only in traced
    (numeric) values share one compiled program, and a cell's folder equals `train` with its values bit
    for bit. Rerunning on the same `out` resumes (or finds the sweep complete).

    Args:
        algo: as for `train`.
        env: as for `train`.
        out: the sweep folder. None makes a new one, ./runs/sweep-<algo>-<env>-<YYYYmmdd-HHMMSS>.
        grid: {key: [values]} as Python values, the Cartesian product of the keys: {"lr": [1e-4, 1e-3],
            "hidden": [(64, 64), (128, 128)]}; a tuple of keys (or "k1,k2") is tied, one value per cell
            for all of them: {("lr_policy", "lr_value"): [5e-4, 1e-3]}.
        random: the number of seeded draws from `space` (0: a grid).
        space: {key: "log:LO:HI" | "uniform:LO:HI" | "choice:A,B"} or the same as a tuple:
            ("log", 1e-4, 1e-2), ("choice", 64, 128).
        preset: named values shared by every cell (`gymlab presets`); None is "study".
        runs: per cell (same run keys in every cell); None keeps the preset's / the default.
        episodes: per run; None keeps the preset's / the default.
        seed: the sweep seed: run i of every cell uses (seed, i); None: 0.
        confirm: re-train the top `confirm` cells on fresh run keys and confirm the best.
        halving: successive halving with this ETA (>= 2), as `gymlab sweep --halving ETA`; 0: every
            cell trains to the full budget.
        rungs: the rungs of `halving` (None: 3), as `--rungs N`.
        rank_by: "iqm" (None: the default) or "mean", what ranks the cells (`--rank-by`).
        yes: allow more cells than the limit (64).
        backend: where the compile groups train, "local" or "ray" (`--backend`).
        address: the Ray cluster to join (`--address HOST:PORT`; None: RAY_ADDRESS, else a local one).
        num_cpus_per_unit: Ray: CPUs (= JAX host devices) per work unit (`--num-cpus-per-unit N`).
        storage: Ray: where work units checkpoint themselves (`--storage URI`; None: the driver holds them).
        quiet: no progress bars or status lines.
        **overrides: config values shared by every cell, as Python values (like `train`'s).

    Raises:
        GymlabError: bad input (an unknown key, a bad value in a cell, nothing to sweep, a folder of another
            sweep, ...), with the CLI's one-line message, before anything trains.
    """
    from gymlab.backends import local
    from gymlab.sweeps import run as sweep_mod

    _configure_jax(numerics)  # before resolving imports the agents, and so JAX
    with user_errors():
        for name, value in (("random", random), ("confirm", confirm), ("halving", halving)) + (
                (("rungs", rungs),) if rungs is not None else ()):
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise GymlabError(f"{name} must be a whole number >= 0, got {value!r}")
        resolved = sweep_mod.resolve(
            algo, env, grid=_sweep_grid(grid), random=random, space=_sweep_space(space), preset=preset,
            overrides=[(key, _from_numpy(value)) for key, value in overrides.items()],
            runs=_from_numpy(runs), episodes=_from_numpy(episodes), seed=_from_numpy(seed), confirm=confirm, yes=yes,
            halving=halving, rungs=rungs, rank_by=rank_by)
        folder = Path(out) if out is not None else _new_folder(f"sweep-{algo}", env)
        with local.open_backend(backend, address, num_cpus_per_unit, quiet=quiet,
                                storage=storage) as where:
            made = sweep_mod.execute(resolved, folder, progress=not quiet, quiet=quiet, backend=where)
    return Sweep(Path(made["out"]), made["spec"], made["rows"], made["ranking"])


def _sweep_grid(grid: Mapping[Any, Any] | None) -> dict[str, list[Any]]:
    """`sweep`'s grid as the spec takes it: tied keys joined by commas, values as plain Python values."""
    _check_mapping("grid", grid, "{'lr': [1e-3, 3e-3]}")
    out: dict[str, list[Any]] = {}
    for key, values in (grid or {}).items():
        name = ",".join(key) if isinstance(key, tuple) else key
        if not isinstance(name, str):
            raise GymlabError(f"grid: a key is a name or a tuple of names, got {key!r}")
        if isinstance(values, (str, bytes)) or not hasattr(values, "__iter__"):
            raise GymlabError(f"grid {name}: expects a list of values, got {values!r}")
        out[name] = [_from_numpy(v) for v in values]
    return out


def _check_mapping(name: str, value: Any, example: str) -> None:
    """Refuse (one line) a `sweep` argument that should be a mapping and is not (a list of pairs, say)."""
    if value is not None and not isinstance(value, Mapping):
        raise GymlabError(f"{name}: expects a mapping of keys to values, e.g. {name}={example}; "
                          f"got a {type(value).__name__}")


def _sweep_space(space: Mapping[str, Any] | None) -> dict[str, str]:
    """`sweep`'s space as the spec takes it: each distribution as its command-line text."""
    _check_mapping("space", space, "{'lr': 'log:1e-4:1e-2'}")
    out: dict[str, str] = {}
    for key, dist in (space or {}).items():
        if isinstance(dist, str):
            out[key] = dist
        elif isinstance(dist, (tuple, list)) and dist and isinstance(dist[0], str):
            kind, *rest = dist
            if kind == "choice" and len(rest) == 1 and isinstance(rest[0], list):
                rest = rest[0]
            out[key] = f"{kind}:" + (",".join if kind == "choice" else ":".join)(_cli_text(v) for v in rest)
        else:
            raise GymlabError(f"space {key}: expects 'log:LO:HI', 'uniform:LO:HI', 'choice:A,B' or a tuple such "
                              f"as ('log', 1e-4, 1e-2), got {dist!r}")
    return out


def _cli_text(value: Any) -> str:
    """A Python value as the command line writes it in a sweep (a tuple's items joined with x)."""
    value = _from_numpy(value)
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, (tuple, list)):
        return "x".join(_cli_text(v) for v in value)
    return repr(value) if isinstance(value, float) else str(value)


@dataclasses.dataclass(frozen=True)
class Reproduction:
    """What `reproduce` made: every experiment's Results by folder (relative to `out`) and the report."""

    results: dict[str, Results]
    report_md: Path
    report_html: Path
    figures: Path
    searches: tuple[Path, ...] = ()  # the study's step-size searches (sweep folders)


@records_call
def reproduce(out: str | PathLike = "results", *, runs: int = 20, ablation_runs: int = 5, seed: int = 0,
              episodes: int | None = None, quiet: bool = False,
              tensorboard: str | PathLike | None = None, searches: bool = True, faithfulness: bool = True,
              validations: Sequence[str | PathLike] = (), numerics: str | None = None) -> Reproduction:
    """The whole study, as `gymlab reproduce`: 4 experiments x `runs` runs, the ablation (`ablation_runs`
    runs per variant; 0 for none), the study's step-size searches (`searches`; sweep folders under
    OUT/searches), figures and report under `out` (resumes). `episodes` caps every budget (a quick
    look); `tensorboard`: experiment OUT/<folder> writes events to TENSORBOARD/<folder>; `faithfulness`:
    OUT/faithfulness.json with the `gymlab validate` folders `validations` (and OUT/validation/*/);
    `numerics` as for `train`."""
    _configure_jax(numerics)
    with user_errors():
        made = _reproduction_module().reproduce(out, runs=runs, ablation_runs=ablation_runs, seed=seed,
                                                episodes=episodes, ablations=ablation_runs > 0, quiet=quiet,
                                                tensorboard=tensorboard, searches=searches,
                                                faithfulness=faithfulness, validations=validations)
    found = {str(Path(f).relative_to(out)): load(f) for f in made["folders"]}
    return Reproduction(found, made["report_md"], made["report_html"], made["figures"], tuple(made["searches"]))


def _reproduction_module() -> Any:
    """The module with `reproduce(out, ...)` (the one place that names it)."""
    from gymlab.workflows import reproduce

    return reproduce


def _configure_jax(numerics: str | None = None) -> None:
    """The CLI's JAX set-up (one host device per core, numerics, compile cache), so bits equal `gymlab
    train`'s; it only takes effect if JAX was not imported before (then an explicit `numerics` must be
    the level JAX runs with: a GymlabError otherwise)."""
    from gymlab import _jax_setup

    _jax_setup.configure(numerics=numerics)


def _from_numpy(value: Any) -> Any:
    """NumPy scalars and arrays as Python numbers and lists (what the config's coercion takes)."""
    if hasattr(value, "tolist") and not isinstance(value, (str, bytes)):
        return value.tolist()
    return value


def _new_folder(algo: str, env: str) -> Path:
    """A folder under ./runs named by algo, env and the time, that does not exist yet."""
    stem = re.sub(r"[^A-Za-z0-9._-]+", "_", f"{algo}-{env}-{time.strftime('%Y%m%d-%H%M%S')}")
    folder, n = DEFAULT_ROOT / stem, 2
    while folder.exists():
        folder, n = DEFAULT_ROOT / f"{stem}-{n}", n + 1
    return folder
