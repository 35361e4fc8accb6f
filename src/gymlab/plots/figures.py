"""Which figures a set of folders gets: one per results folder, a comparison per environment with several
algorithms, an ablation per (algo, env) with several folders (`plots.curves`), and a sweep folder's
figures (`plots.sweep`). PNG and PDF.
"""

from __future__ import annotations

from collections.abc import Sequence
from os import PathLike
from pathlib import Path

from gymlab.plots.common import slug
from gymlab.plots.curves import draw_curves
from gymlab.plots.sweep import plot_sweep
from gymlab.stats import core as stats
from gymlab.store.files import output_folder
from gymlab.store.labels import difference_labels, display_name
from gymlab.store.results import Results, load_all
from gymlab.store.sweep_folder import is_sweep


def _unique(stem: str, taken: set[str]) -> str:
    """`stem`, or stem_2, stem_3, ... if already used."""
    name, i = stem, 2
    while name in taken:
        name, i = f"{stem}_{i}", i + 1
    taken.add(name)
    return name


def curves_stem(experiments: Sequence[Results]) -> str:
    """The file stem of the figure of `experiments` (one env): curves_<algo>_<env>_<folder>, the
    algorithms and the folders ("_vs_") joined where there are several."""
    algos = "_".join(dict.fromkeys(e.algo for e in experiments))
    return slug(f"curves_{algos}_{experiments[0].env}_" + "_vs_".join(e.path.name for e in experiments))


def curves_title(exp: Results) -> str:
    """The title of one folder's figure: "REINFORCE on CartPole-v0 (folder)"."""
    return f"{exp.name} ({exp.path.name})"


def figure_plan(experiments: Sequence[Results]) -> list[tuple[str, str, list[tuple[str, Results]]]]:
    """(file stem, title, series) for each figure: one per folder; per env with several algorithms,
    a comparison; per (algo, env) with several folders, an ablation labelled by config differences."""
    taken: set[str] = set()
    plan = []
    for exp in experiments:
        plan.append((_unique(curves_stem([exp]), taken), curves_title(exp), [(display_name(exp.algo), exp)]))
    for env in dict.fromkeys(e.env for e in experiments):
        group = [e for e in experiments if e.env == env]
        if len({e.algo for e in group}) > 1:
            labels = {id(e): display_name(e.algo) for e in group}
            for algo in {e.algo for e in group}:  # several folders of one algorithm: add what differs
                same = [e for e in group if e.algo == algo]
                if len(same) > 1:
                    labels.update({id(e): f"{labels[id(e)]} ({d})" for e, d in zip(same, difference_labels(same))})
            title = f"{' vs '.join(dict.fromkeys(display_name(e.algo) for e in group))} on {env}"
            plan.append((_unique(slug(f"compare_{env}"), taken), title, [(labels[id(e)], e) for e in group]))
        for algo in dict.fromkeys(e.algo for e in group):
            variants = [e for e in group if e.algo == algo]
            if len(variants) > 1:
                stem = _unique(slug(f"ablation_{algo}_{env}"), taken)
                plan.append((stem, f"{display_name(algo)} on {env}: variants",
                             list(zip(difference_labels(variants), variants))))
    return plan


def empty_reason(series: Sequence[tuple[str, Results]]) -> str | None:
    """Why the curves figure of `series` would be empty (no folder has a finite run), or None."""
    return "no run stayed finite" if all(stats.split_finite(e.records)[0].empty for _, e in series) else None


def plot_experiments(experiments: Sequence[Results], out_dir: str | PathLike, band: str = "std",
                     left_out: list[str] | None = None) -> list[tuple[str, list[Path]]]:
    """Draw every figure of `figure_plan`; (title, [png, pdf]) for each. A figure that would be empty is
    not drawn: "TITLE: no figure, WHY" is appended to `left_out`."""
    drawn, left_out = [], [] if left_out is None else left_out
    for stem, title, series in figure_plan(experiments):
        if (why := empty_reason(series)) is not None:
            left_out.append(f"{title}: no figure, {why}")
        else:
            drawn.append((title, draw_curves(series, Path(out_dir) / stem, band, title)))
    return drawn


def plot_folders(dirs: Sequence[str | PathLike], out_dir: str | PathLike, band: str = "std",
                 left_out: list[str] | None = None) -> list[Path]:
    """Figures (PNG and PDF) of the results folders `dirs` into `out_dir`; the paths written. A sweep
    folder (one holding sweep.yaml) gets the sweep figures of `gymlab.plots.sweep`; a file as `out_dir` is
    refused before anything is read; figures that would be empty are left out, as in `plot_experiments`."""
    out_dir = output_folder(out_dir)
    sweeps = [d for d in dirs if is_sweep(d)]
    plain = [d for d in dirs if not is_sweep(d)]
    experiments = load_all(plain) if plain or not sweeps else []
    figures = plot_experiments(experiments, out_dir, band, left_out) if experiments else []
    figures += [fig for d in sweeps for fig in plot_sweep(d, out_dir, band)]
    return [p for _, paths in figures for p in paths]
