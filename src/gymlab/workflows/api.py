"""The Python API: train, load and reproduce from a script or a notebook, each returning `Results`.

    import gymlab
    res = gymlab.train("dqn", "CartPole-v0", preset="tuned", runs=5, episodes=300, lr=1e-3, hidden=(128, 128))
    res.summary                  # converged mean length ± std, CI, runs solved, episodes to solve
    res.curves()                 # per episode: mean/std/count over runs of length and return (DataFrame)
    res.plot()                   # the study's figure, a matplotlib Figure; res.plot(other) overlays
    res.evaluate(episodes=100)   # greedy evaluation of every run's final parameters
    gymlab.load(res.path)        # the same Results from the folder

Everything goes through the same runner, folders and checks as the `gymlab` command line. Bad input
raises `gymlab.GymlabError` whose message is the one line the CLI prints after `error:`.
"""

from __future__ import annotations

import contextlib
import dataclasses
import re
import time
from collections.abc import Iterator, Sequence
from os import PathLike
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gymlab.errors import GymlabError
from gymlab.store import results as results_mod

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
             title: str = "") -> Figure:
        """The study's figure (episode vs. cumulative steps; mean episode length with a band: "std",
        "se" or "ci") of these results and `others` (same environment) overlaid, as a matplotlib Figure."""
        from gymlab.plots import figures
        from gymlab.store import folders

        with user_errors():
            experiments = [folders.Experiment(Path(r.path or "."), r.config, r.metadata, r.records)
                           for r in (self, *others)]
            names = list(labels) if labels is not None else _labels(experiments)
            if len(names) != len(experiments):
                raise ValueError(f"labels: {len(names)} given for {len(experiments)} results")
            return figures.curves_figure(list(zip(names, experiments)), band, title)

    def evaluate(self, episodes: int = 100, seed: int = 0):
        """Greedy evaluation of every run's final parameters over `episodes` episodes: one row per run
        (mean/std/min/max length, mean return)."""
        _configure_jax()
        with user_errors():
            return super().evaluate(episodes=episodes, seed=seed)


def _labels(experiments: list) -> list[str]:
    """"DQN" for one; "DQN tuned", "DQN study" for presets that tell them apart; else what differs."""
    from gymlab.store import folders

    names = [f"{folders.display_name(e.algo)} {e.config.get('preset', '')}".strip() for e in experiments]
    if len(experiments) == 1:
        return [folders.display_name(experiments[0].algo)]
    return names if len(set(names)) == len(names) else folders.difference_labels(experiments)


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
    **overrides: Any,
) -> Results:
    """Train `algo` on `env` for `runs` independent runs, as `gymlab train` does; the folder's Results.

    Args:
        algo: "reinforce" or "dqn".
        env: "CartPole-v0", "CartPole-v1", "Acrobot-v1", or "gymnasium:<id>" (a Gymnasium env with a
            Box observation and Discrete actions, stepped in a host loop).
        preset: named values (`gymlab presets`); None is "study", the study's hyperparameters.
        runs: independent runs; run i uses the key (seed, i) alone.
        episodes: episodes per run; None keeps the preset's budget (1000 if it has none).
        seed: the experiment seed.
        out: the results folder. None makes a new one, ./runs/<algo>-<env>-<YYYYmmdd-HHMMSS>. An
            existing folder of the same experiment resumes (or is returned as it is if complete); with
            a larger `episodes` a complete one is continued, bit-identical to that budget from the start.
        quiet: no progress bar or status lines (the bar shows in a terminal and in Jupyter).
        tensorboard: a folder for TensorBoard event files (run_000, ... one per run), written after
            every chunk of episodes; needs the `tensorboard` extra.
        **overrides: config values as Python values, winning over the preset: lr=1e-3,
            hidden=(128, 128), chunk_episodes=25, ... (`gymlab presets` lists the keys).

    Raises:
        GymlabError: bad input (unknown algorithm, environment, preset or key, a value out of range, a
            folder of another experiment), with the CLI's one-line message; nothing written is lost.
    """
    from gymlab.configs.experiment import resolve_config
    from gymlab.experiments.runner import run_experiment

    _configure_jax()  # before resolving the config imports the agents, and so JAX
    values = {"runs": runs, "seed": seed} | ({"episodes": episodes} if episodes is not None else {})
    pairs = [(key, _plain(value)) for key, value in (overrides | values).items()]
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


@dataclasses.dataclass(frozen=True)
class Reproduction:
    """What `reproduce` made: every experiment's Results by folder (relative to `out`) and the report."""

    results: dict[str, Results]
    report_md: Path
    report_html: Path
    figures: Path
    searches: tuple[Path, ...] = ()  # the study's step-size searches (sweep folders)


def reproduce(out: str | PathLike = "results", *, runs: int = 20, ablation_runs: int = 5, seed: int = 0,
              episodes: int | None = None, quiet: bool = False,
              tensorboard: str | PathLike | None = None, searches: bool = True, faithfulness: bool = True,
              validations: Sequence[str | PathLike] = ()) -> Reproduction:
    """The whole study, as `gymlab reproduce`: 4 experiments x `runs` runs, the ablation (`ablation_runs`
    runs per variant; 0 for none), the study's step-size searches (`searches`; sweep folders under
    OUT/searches), figures and report under `out` (resumes). `episodes` caps every budget (a quick
    look); `tensorboard`: experiment OUT/<folder> writes events to TENSORBOARD/<folder>; `faithfulness`:
    OUT/faithfulness.json with the `gymlab validate` folders `validations` (and OUT/validation/*/)."""
    _configure_jax()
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


def _configure_jax() -> None:
    """The CLI's JAX set-up (one host device per core, compile cache), so bits equal `gymlab train`'s;
    it only takes effect if JAX was not imported before."""
    from gymlab import _jax_setup

    _jax_setup.configure()


def _plain(value: Any) -> Any:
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
