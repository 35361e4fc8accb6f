"""The study's learning-curve figures, drawn from saved results (PNG and PDF).

Each figure has the study's two panels: (above) episode number as a function of the cumulative time
steps taken up to that episode, averaged over runs; (below) mean episode length per episode over runs
with a band (±1 std by default, as the study; ±1 standard error or a 95% Student-t CI as options) and the
environment's solve threshold. Runs that became non-finite are left out and the legend says how many.
Episode numbers count from 1. Matplotlib's object API is used (no pyplot): no global state, Agg output.
"""

from __future__ import annotations

import textwrap

import re
from collections.abc import Sequence
from os import PathLike
from pathlib import Path

from matplotlib.figure import Figure

from gymlab.envs.specs import get_spec
from gymlab.stats import core as stats
from gymlab.store.folders import Experiment, difference_labels, display_name, load_experiments

BANDS = {"std": "±1 std over runs", "se": "±1 standard error", "ci": "95% CI of the mean (t)"}
DPI = 120


def _slug(text: str) -> str:
    """A file-name-safe version of `text`."""
    return re.sub(r"[^A-Za-z0-9._-]+", "_", text).strip("_") or "figure"


def _draw_series(ax_steps, ax_len, exp: Experiment, label: str, band: str, color: str) -> None:
    """One experiment's two curves on the two panels (finite runs only)."""
    records, excluded = stats.split_finite(exp.records)
    runs = records["run"].nunique()
    note = f"{label} ({runs} runs" + (f"; {len(excluded)} non-finite excluded)" if excluded else ")")
    if records.empty:
        ax_len.plot([], [], color=color, label=f"{note}: no finite run")
        return
    first = records["episode"].min()
    steps = stats.mean_cum_steps(records)
    ax_steps.plot(steps["cum_steps"], steps["episode"] - first + 1, color=color, label=note)
    curve = stats.per_episode_length(records, band)
    episode = curve["episode"] - first + 1
    ax_len.plot(episode, curve["mean"], color=color, lw=1.2, label=note)
    ax_len.fill_between(episode, curve["lower"], curve["upper"], color=color, alpha=0.25, lw=0)


def save_figure(fig: Figure, stem: Path) -> list[Path]:
    """`fig` saved as stem.png and stem.pdf (folders made); the two paths."""
    stem.parent.mkdir(parents=True, exist_ok=True)
    paths = [stem.with_suffix(".png"), stem.with_suffix(".pdf")]
    fig.savefig(paths[0], dpi=DPI)
    fig.savefig(paths[1])
    return paths


def curves_figure(series: Sequence[tuple[str, Experiment]], band: str = "std", title: str = "") -> Figure:
    """The study's two-panel figure of the (label, experiment) series, all on one env."""
    if band not in BANDS:
        raise ValueError(f"band must be one of {', '.join(BANDS)}, not {band!r}")
    envs = {exp.env for _, exp in series}
    if len(envs) != 1:
        raise ValueError(f"one figure shows one environment, got {sorted(envs)}")
    spec = get_spec(envs.pop())
    fig = Figure(figsize=(7, 8), layout="constrained")
    ax_steps, ax_len = fig.subplots(2, 1)
    colors = [f"C{i % 10}" for i in range(len(series))]
    for (label, exp), color in zip(series, colors):  # long labels wrap, so the legend keeps the axes' size
        _draw_series(ax_steps, ax_len, exp, textwrap.fill(label, 48), band, color)
    sign = "≥" if spec.length_goal == "max" else "≤"
    ax_len.axhline(spec.solved_length, color="k", ls="--", lw=1,
                   label=f"solved: 100-episode mean {sign} {spec.solved_length:g}")
    ax_steps.set(xlabel="cumulative time steps (mean over runs)", ylabel="episode",
                 title=title or spec.id)
    ax_len.set(xlabel="episode", ylabel="episode length (steps)", ylim=(0, spec.max_episode_steps * 1.05))
    ax_len.set_title(f"mean over runs, band: {BANDS[band]}", fontsize=9)
    for ax in (ax_steps, ax_len):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    return fig


def draw_curves(series: Sequence[tuple[str, Experiment]], stem: Path, band: str = "std", title: str = "") -> list[Path]:
    """`curves_figure` of the series saved as stem.png and stem.pdf."""
    return save_figure(curves_figure(series, band, title), stem)


def _unique(stem: str, taken: set[str]) -> str:
    """`stem`, or stem_2, stem_3, ... if already used."""
    name, i = stem, 2
    while name in taken:
        name, i = f"{stem}_{i}", i + 1
    taken.add(name)
    return name


def figure_plan(experiments: Sequence[Experiment]) -> list[tuple[str, str, list[tuple[str, Experiment]]]]:
    """(file stem, title, series) for each figure: one per folder; per env with several algorithms,
    a comparison; per (algo, env) with several folders, an ablation labelled by config differences."""
    taken: set[str] = set()
    plan = []
    for exp in experiments:
        plan.append((_unique(_slug(f"curves_{exp.algo}_{exp.env}_{exp.path.name}"), taken),
                     f"{exp.name} ({exp.path.name})", [(display_name(exp.algo), exp)]))
    for env in dict.fromkeys(e.env for e in experiments):
        group = [e for e in experiments if e.env == env]
        if len({e.algo for e in group}) > 1:
            labels = {id(e): display_name(e.algo) for e in group}
            for algo in {e.algo for e in group}:  # several folders of one algorithm: add what differs
                same = [e for e in group if e.algo == algo]
                if len(same) > 1:
                    labels.update({id(e): f"{labels[id(e)]} ({d})" for e, d in zip(same, difference_labels(same))})
            title = f"{' vs '.join(dict.fromkeys(display_name(e.algo) for e in group))} on {env}"
            plan.append((_unique(_slug(f"compare_{env}"), taken), title, [(labels[id(e)], e) for e in group]))
        for algo in dict.fromkeys(e.algo for e in group):
            variants = [e for e in group if e.algo == algo]
            if len(variants) > 1:
                stem = _unique(_slug(f"ablation_{algo}_{env}"), taken)
                plan.append((stem, f"{display_name(algo)} on {env}: variants",
                             list(zip(difference_labels(variants), variants))))
    return plan


def plot_experiments(experiments: Sequence[Experiment], out_dir: str | PathLike,
                     band: str = "std") -> list[tuple[str, list[Path]]]:
    """Draw every figure of `figure_plan`; (title, [png, pdf]) for each."""
    out = Path(out_dir)
    return [(title, draw_curves(series, out / stem, band, title)) for stem, title, series in figure_plan(experiments)]


def plot_folders(dirs: Sequence[str | PathLike], out_dir: str | PathLike, band: str = "std") -> list[Path]:
    """Figures (PNG and PDF) of the results folders `dirs` into `out_dir`; the paths written. A sweep
    folder (one holding sweep.yaml) gets the sweep figures of `gymlab.plots.sweep`."""
    from gymlab.plots.sweep import plot_sweep  # it draws with this module's helpers
    from gymlab.store.sweep_folder import is_sweep

    sweeps = [d for d in dirs if is_sweep(d)]
    plain = [d for d in dirs if not is_sweep(d)]
    experiments = load_experiments(plain) if plain or not sweeps else []
    figures = plot_experiments(experiments, out_dir, band) if experiments else []
    figures += [fig for d in sweeps for fig in plot_sweep(d, out_dir, band)]
    return [p for _, paths in figures for p in paths]
