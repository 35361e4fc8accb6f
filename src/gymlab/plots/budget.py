"""Budget sensitivity: the converged length an experiment would report had it stopped after B episodes.

For each budget B on a grid up to a folder's episodes, each finite run's converged length at B is the
mean length of its `WINDOW` episodes ending at episode B (`stats.converged_at_budgets`); the figure shows
the mean over runs with its bootstrap 95% CI, one line per results folder of one (algo, env), and the
study's number, so one can read at what budget, if any, the study's number is reached.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from gymlab.errors import GymlabError
from gymlab.plots.common import save_figure
from gymlab.stats import core as stats
from gymlab.store.labels import display_name
from gymlab.store.results import Results

BUDGET_POINTS = 40


def budget_grid(episodes: int, points: int = BUDGET_POINTS, window: int = stats.WINDOW) -> np.ndarray:
    """About `points` budgets from one full window (or `episodes`, if fewer) to `episodes`, both included."""
    first = min(window, episodes)
    return np.unique(np.linspace(first, episodes, points).round().astype(int))


def budget_gap(exp: Results, window: int = stats.WINDOW) -> str | None:
    """Why `exp` has no budget curve to draw (no finite run; no run longer than one window, which leaves a
    single budget), or None."""
    records, _ = stats.split_finite(exp.records)
    if records.empty:
        return "no run stayed finite"
    episodes = int(records.groupby("run").size().min())
    if episodes <= window:
        return f"its runs have {episodes} episodes, no more than the {window}-episode window (a single budget)"
    return None


def budget_curve(exp: Results, budgets: np.ndarray | None = None, window: int = stats.WINDOW) -> pd.DataFrame:
    """Columns budget, mean, ci_low, ci_high, n: converged length at each budget over the finite runs
    (budgets default to `budget_grid` up to the fewest episodes any run has)."""
    records, _ = stats.split_finite(exp.records)
    if records.empty:
        raise GymlabError(f"{exp.path}: no run stayed finite, no budget curve")
    if budgets is None:
        budgets = budget_grid(int(records.groupby("run").size().min()), window=window)
    at = stats.converged_at_budgets(records, budgets, window)
    cis = [stats.bootstrap_ci(at[:, j], normal="scipy") for j in range(at.shape[1])]
    return pd.DataFrame({"budget": budgets, "mean": at.mean(axis=0), "ci_low": [c[0] for c in cis],
                         "ci_high": [c[1] for c in cis], "n": at.shape[0]})


def budget_reached(curve: pd.DataFrame, study_mean: float, higher_is_better: bool) -> dict[str, int | None]:
    """The first budget whose CI contains `study_mean`, and the first whose mean is at least as good."""
    inside = curve[(curve["ci_low"] <= study_mean) & (study_mean <= curve["ci_high"])]
    good = curve[curve["mean"] >= study_mean] if higher_is_better else curve[curve["mean"] <= study_mean]
    first = lambda frame: int(frame["budget"].iloc[0]) if len(frame) else None  # noqa: E731
    return {"first_in_ci": first(inside), "first_mean_reaches": first(good)}


def budget_figure(series: Sequence[tuple[str, Results]], study_mean: float | None = None,
                  study_label: str = "study", curves: Sequence[pd.DataFrame] | None = None) -> Figure:
    """Converged length against the episode budget, one line (mean, 95% CI band) per (label, experiment)
    of one (algo, env); the study's number as a horizontal line, where a line's CI first holds it as ▼."""
    keys = {(e.algo, e.env) for _, e in series}
    if len(keys) != 1:
        raise GymlabError(f"a budget figure shows one (algo, env), got {sorted(keys)}")
    for label, e in series:
        if (gap := budget_gap(e)) is not None:
            raise GymlabError(f"{label}: no budget figure: {gap}")
    exp = series[0][1]
    spec = exp.env_spec
    curves = [budget_curve(e) for _, e in series] if curves is None else curves
    fig = Figure(figsize=(7.6, 4.4), layout="constrained")
    ax = fig.subplots()
    handles = []
    for i, ((label, e), curve) in enumerate(zip(series, curves)):
        color = f"C{i % 10}"
        ax.plot(curve["budget"], curve["mean"], color=color, lw=1.4,
                label=f"{label} ({int(curve['n'].iloc[0])} finite runs)")
        ax.fill_between(curve["budget"], curve["ci_low"], curve["ci_high"], color=color, alpha=0.2, lw=0)
        if study_mean is not None:
            first = budget_reached(curve, study_mean, stats.higher_is_better(spec))["first_in_ci"]
            if first is not None:
                ax.plot([first], [study_mean], marker="v", ms=8, color=color, mec="k", mew=0.5, ls="none", zorder=4)
    if study_mean is not None:
        ax.axhline(study_mean, color="k", ls="--", lw=1)
        handles.append(Line2D([], [], color="k", ls="--", lw=1, label=f"{study_label}: {study_mean:g}"))
        handles.append(Line2D([], [], color="0.5", marker="v", mec="k", mew=0.5, ls="none",
                              label="first budget whose 95% CI holds it"))
    sign = "≥" if spec.length_goal == "max" else "≤"
    ax.axhline(spec.solved_length, color="k", ls=":", lw=0.9)
    handles.append(Line2D([], [], color="k", ls=":", lw=0.9,
                          label=f"solved: 100-episode mean {sign} {spec.solved_length:g}"))
    ax.set(xlabel="episode budget B (episodes per run)", ylabel="converged length at B (steps)",
           ylim=(0, spec.max_episode_steps * 1.05), xlim=(0, None))
    ax.set_title(f"{display_name(exp.algo)} on {exp.env}: converged length against the budget\n"
                 f"mean over finite runs of the mean of episodes B-{stats.WINDOW - 1}..B, bootstrap 95% CI",
                 fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(handles=ax.get_legend_handles_labels()[0] + handles, fontsize=7, loc="upper left",
              bbox_to_anchor=(1.01, 1.0), frameon=False)
    return fig


def draw_budget(series: Sequence[tuple[str, Results]], stem: Path, study_mean: float | None = None,
                study_label: str = "study") -> tuple[list[Path], list[pd.DataFrame]]:
    """`budget_figure` saved as stem.png and stem.pdf; the paths and the curves drawn (one per series)."""
    curves = [budget_curve(e) for _, e in series]
    return save_figure(budget_figure(series, study_mean, study_label, curves), stem), curves
