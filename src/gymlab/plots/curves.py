"""The study's learning-curve figure, drawn from saved results (PNG and PDF).

The figure has the study's two panels: (above) episode number as a function of the cumulative time
steps taken up to that episode, averaged over runs; (below) mean episode length per episode over runs
with a band (±1 std by default, as the study; ±1 standard error or a 95% Student-t CI as options) and the
environment's solve threshold. A figure of several algorithms adds a third panel, the mean length
against the mean cumulative environment steps: the fair axis between algorithms that learn from
different numbers of steps per episode (PPO steps several envs at once). Runs that became non-finite
are left out and the legend says how many.
Episode numbers count from 1. Matplotlib's object API is used (no pyplot): no global state, Agg output.
"""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from pathlib import Path

from matplotlib.figure import Figure

from gymlab.plots.common import save_figure
from gymlab.stats import core as stats
from gymlab.store.results import Results

BANDS = {"std": "±1 std over runs", "se": "±1 standard error", "ci": "95% CI of the mean (t)"}


def _draw_series(ax_steps, ax_len, exp: Results, label: str, band: str, color: str, ax_by_steps=None) -> None:
    """One experiment's curves on the panels (finite runs only)."""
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
    if ax_by_steps is not None:  # the same curve against the mean cumulative steps at each episode
        at = curve.merge(steps, on="episode")
        ax_by_steps.plot(at["cum_steps"], at["mean"], color=color, lw=1.2, label=note)
        ax_by_steps.fill_between(at["cum_steps"], at["lower"], at["upper"], color=color, alpha=0.25, lw=0)


def curves_figure(series: Sequence[tuple[str, Results]], band: str = "std", title: str = "") -> Figure:
    """The study's two-panel figure of the (label, experiment) series, all on one env."""
    if band not in BANDS:
        raise ValueError(f"band must be one of {', '.join(BANDS)}, not {band!r}")
    envs = {exp.env for _, exp in series}
    if len(envs) != 1:
        raise ValueError(f"one figure shows one environment, got {sorted(envs)}")
    spec = series[0][1].env_spec
    by_steps = len({exp.algo for _, exp in series}) > 1
    fig = Figure(figsize=(7, 11 if by_steps else 8), layout="constrained")
    axes = fig.subplots(3 if by_steps else 2, 1)
    ax_steps, ax_len = axes[0], axes[1]
    ax_by_steps = axes[2] if by_steps else None
    colors = [f"C{i % 10}" for i in range(len(series))]
    for (label, exp), color in zip(series, colors):  # long labels wrap, so the legend keeps the axes' size
        _draw_series(ax_steps, ax_len, exp, textwrap.fill(label, 48), band, color, ax_by_steps)
    sign = "≥" if spec.length_goal == "max" else "≤"
    for ax in axes[1:]:
        ax.axhline(spec.solved_length, color="k", ls="--", lw=1,
                   label=f"solved: 100-episode mean {sign} {spec.solved_length:g}")
    ax_steps.set(xlabel="cumulative time steps (mean over runs)", ylabel="episode",
                 title=title or spec.id)
    ax_len.set(xlabel="episode", ylabel="episode length (steps)", ylim=(0, spec.max_episode_steps * 1.05))
    ax_len.set_title(f"mean over runs, band: {BANDS[band]}", fontsize=9)
    if by_steps:
        ax_by_steps.set(xlabel="cumulative time steps (mean over runs)", ylabel="episode length (steps)",
                        ylim=(0, spec.max_episode_steps * 1.05))
        ax_by_steps.set_title("the same against environment steps, the fair axis between algorithms", fontsize=9)
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    return fig


def draw_curves(series: Sequence[tuple[str, Results]], stem: Path, band: str = "std", title: str = "") -> list[Path]:
    """`curves_figure` of the series saved as stem.png and stem.pdf."""
    return save_figure(curves_figure(series, band, title), stem)
