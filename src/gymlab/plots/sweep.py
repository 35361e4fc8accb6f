"""Figures of a sweep folder (PNG and PDF): sensitivity per swept key, a heatmap of a two-key grid, the
learning curves of the top cells, and for successive halving every cell's score at every rung. Read from
sweep.yaml, sweep.parquet, ranking.json and cells/ only.

Sensitivity: converged length (IQM over a cell's runs, bootstrap 95% CI band: ranking.json's numbers,
`stats.sweep_scores.read_ranking`) against the key's value, on a log axis where the key is a rate (its name
holds "lr", or its positive values span more than a decade); each run is a faint point (runs that went
non-finite as crosses: the sweep scores the lengths they played); the chosen value (confirmed best, else
best-ranked) and the preset's value are marked. In a grid over several keys, one line per combination of
the other keys' values; with successive halving, one colour per rung reached (a cell is scored there).
"""

from __future__ import annotations

from collections.abc import Sequence
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Rectangle
from matplotlib.ticker import NullFormatter

from gymlab.plots.common import save_figure, slug
from gymlab.plots.curves import curves_figure
from gymlab.stats.sweep_scores import Ranking, read_ranking
from gymlab.store import results
from gymlab.store.labels import display_name
from gymlab.store.sweep_folder import Sweep, as_number, load_sweep

TOP_CELLS = 4
CHOSEN, PRESET = "#d62728", "0.35"


def is_rate(key: str, values: Sequence[Any]) -> bool:
    """Whether a key is drawn on a log axis: a learning rate by name, or positive values over > 1 decade."""
    numbers = [as_number(v) for v in values]
    if any(n is None for n in numbers):
        return False
    positive = all(n > 0 for n in numbers)
    return positive and ("lr" in key.lower() or max(numbers) / min(numbers) > 10)


def value_label(value: Any) -> str:
    """A value as a tick label: 0.0005 -> "5e-04"-free "0.0005", 1e-05 -> "1e-05"."""
    number = as_number(value)
    return f"{number:g}" if number is not None else str(value)


def _axis(key: str, values: Sequence[Any]) -> tuple[dict[str, float], bool, bool]:
    """({value label: x position}, log axis?, numeric?) of a key: numbers, else category positions."""
    if all(as_number(v) is not None for v in values):
        return {value_label(v): float(as_number(v)) for v in values}, is_rate(key, values), True
    return {lab: float(i) for i, lab in enumerate(dict.fromkeys(value_label(v) for v in values))}, False, False


def _offset(x: np.ndarray, log: bool, shift: float | np.ndarray, step: float) -> np.ndarray:
    """x moved sideways by `shift` x 8% of `step`, the axis' smallest spacing (in decades on a log axis)."""
    return x * 10 ** (0.08 * shift * step) if log else x + 0.08 * shift * step


def _runs(ax, sweep: Sweep, cells: list[str], xs: np.ndarray, log: bool, step: float, color: str) -> None:
    """The search runs of `cells` at `xs` as faint points (non-finite ones as crosses), jittered a little."""
    rows = sweep.phase_rows("search").set_index("cell")
    rng = np.random.default_rng(0)
    for cell, x in zip(cells, xs):
        if cell not in rows.index:
            continue
        runs = rows.loc[[cell]]
        for finite, marker in ((True, "o"), (False, "x")):
            y = runs.loc[runs["finite"] == finite, "converged_mean"].to_numpy(float)
            jitter = _offset(np.full(y.size, x), log, rng.uniform(-0.6, 0.6, y.size), step)
            ax.scatter(jitter, y, s=9 if finite else 14, marker=marker, color=color if finite else "0.3",
                       alpha=0.35 if finite else 0.7, lw=0 if finite else 0.8, zorder=2)


def _marks(ax, sweep: Sweep, key: str, ranking: Ranking, positions: dict[str, float], log: bool,
           numeric: bool) -> list[Line2D]:
    """Vertical lines at the chosen and the preset's value, the solved line; their legend handles."""
    spec, cells, chosen = sweep.env_spec, sweep.cell_values, ranking.chosen
    ax.axvline(positions[value_label(cells[chosen][key])], color=CHOSEN, lw=1, alpha=0.6)
    handles = [Line2D([], [], color=CHOSEN, marker="*", ms=11, mec="k", mew=0.6, lw=1,
                      label=f"chosen ({ranking.how_chosen}): {key}={value_label(cells[chosen][key])}")]
    preset = sweep.preset_value(key)
    x_preset = None if preset is None else positions.get(value_label(preset), as_number(preset) if numeric else None)
    if x_preset is not None and not (log and x_preset <= 0):
        ax.axvline(x_preset, color=PRESET, ls="--", lw=1)
        handles.append(Line2D([], [], color=PRESET, ls="--", lw=1,
                              label=f"preset ({sweep.spec.get('preset') or 'default'}): {key}={value_label(preset)}"))
    sign = "≥" if spec.length_goal == "max" else "≤"
    ax.axhline(spec.solved_length, color="k", ls=":", lw=0.9)
    handles.append(Line2D([], [], color="k", ls=":", lw=0.9,
                          label=f"solved: 100-episode mean {sign} {spec.solved_length:g}"))
    handles.append(Line2D([], [], color="0.4", marker="o", ls="none", alpha=0.5, ms=3, label="one run"))
    if (~sweep.phase_rows("search")["finite"]).any():
        handles.append(Line2D([], [], color="0.3", marker="x", ls="none", ms=4,
                              label="non-finite run (scored as played)"))
    return handles


def sensitivity_figure(sweep: Sweep, key: str, ranking: Ranking | None = None) -> Figure:
    """Converged length against one swept key: IQM with CI band per line, runs as points, marks."""
    ranking = read_ranking(sweep) if ranking is None else ranking
    scores, chosen = ranking.scores, ranking.chosen
    cells = sweep.cell_values
    positions, log, numeric = _axis(key, [v[key] for v in cells.values()])
    others = [k for k in sweep.axes if k != key]
    groups: dict[str, list[str]] = {}
    random = sweep.spec.get("mode", "grid") == "random"
    for name, values in cells.items():  # one line (or series) per combination of the other keys' values
        groups.setdefault(", ".join(f"{k}={value_label(values[k])}" for k in others), []).append(name)
    if random and len(groups) == len(cells) > 1:  # continuous draws: no two cells share the others' values
        groups = {"": list(cells)}
    if sweep.halving:  # each cell is scored at the last rung it reached: one colour per rung
        groups = {f"{base + ', ' if base else ''}{_reached(sweep, scores, r)}": kept
                  for base, names in groups.items()
                  for r in sorted({int(scores.loc[n, "rung"]) for n in names}, reverse=True)
                  if (kept := [n for n in names if int(scores.loc[n, "rung"]) == r])}
    joined = not random or not others
    ticks = sorted(set(positions.values()))
    step = float(np.diff(np.log10(ticks) if log else ticks).min()) if len(ticks) > 1 else 1.0
    fig = Figure(figsize=(8.2, 4.4), layout="constrained")
    ax = fig.subplots()
    for i, (group, names) in enumerate(groups.items()):
        color, shift = f"C{i % 10}", (i - (len(groups) - 1) / 2) * 0.5 if len(groups) > 1 else 0.0
        names = sorted(names, key=lambda n: positions[value_label(cells[n][key])])
        xs = _offset(np.array([positions[value_label(cells[n][key])] for n in names]), log, shift, step)
        s = scores.loc[names]
        label = f"IQM, 95% CI ({group})" if group else "IQM over runs, 95% CI"
        if joined and len(names) > 1:
            ax.plot(xs, s["iqm"], "o-", color=color, lw=1.4, ms=4, label=label, zorder=3)
            ax.fill_between(xs, s["iqm_low"], s["iqm_high"], color=color, alpha=0.18, lw=0)
        else:
            err = np.abs(np.vstack([s["iqm_low"], s["iqm_high"]]) - s["iqm"].to_numpy())
            ax.errorbar(xs, s["iqm"], yerr=np.nan_to_num(err), fmt="o", color=color, ms=4, capsize=2,
                        label=label, zorder=3)
        _runs(ax, sweep, names, xs, log, step, color)
        if chosen in names:
            j = names.index(chosen)
            ax.plot(xs[j], s["iqm"].iloc[j], marker="*", ms=15, color=CHOSEN, mec="k", mew=0.6, ls="none", zorder=4)
    spec = sweep.env_spec
    handles = _marks(ax, sweep, key, ranking, positions, log, numeric)
    if log:
        ax.set_xscale("log")
        if not (random and numeric):  # a random search keeps matplotlib's own (minor) tick labels
            ax.xaxis.set_minor_formatter(NullFormatter())
    names_at = {x: lab for lab, x in positions.items()}
    if not (random and numeric):  # a random search's values are too many and too close to label each
        ax.set_xticks(ticks, labels=[names_at[t] for t in ticks], rotation=30 if len(ticks) > 6 else 0)
    runs = int(scores["runs"].max()) if len(scores) else 0
    ax.set(xlabel=sweep.axis_label(key) + (" (log scale)" if log else ""), ylabel="converged episode length (steps)",
           ylim=(0, spec.max_episode_steps * 1.05))
    ax.set_title(f"{display_name(sweep.algo)} on {sweep.env}: sensitivity to {sweep.axis_label(key)}\n"
                 f"IQM over a cell's runs ({runs} per cell) of the last-100-episode mean, bootstrap 95% CI "
                 f"(from {ranking.source})", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(handles=ax.get_legend_handles_labels()[0] + handles, fontsize=7, loc="upper left",
              bbox_to_anchor=(1.01, 1.0), frameon=False)
    return fig


def _reached(sweep: Sweep, scores: pd.DataFrame, rung: int) -> str:
    """"reached rung 3 (450 episodes)" or "stopped at rung 1 (50 episodes)"."""
    plan = sweep.halving
    verb = "reached" if rung == plan["rungs"] - 1 else "stopped at"
    return f"{verb} rung {rung + 1} ({plan['episodes'][rung]} episodes)"


def rungs_figure(sweep: Sweep, ranking: Ranking | None = None) -> Figure:
    """Successive halving: every cell's IQM (bootstrap 95% CI on the survivors) against the episodes of each
    rung it reached, one line per cell; the survivors' lines continue, the chosen cell is marked."""
    ranking = read_ranking(sweep) if ranking is None else ranking
    plan, spec = sweep.halving, sweep.env_spec
    if not plan:
        raise ValueError(f"{sweep.path} is not a successive-halving sweep")
    fig = Figure(figsize=(8.2, 4.4), layout="constrained")
    ax = fig.subplots()
    curves: dict[str, list[tuple[int, dict]]] = {}
    for entry in ranking.data["rungs"]:
        for s in entry["cells"]:
            curves.setdefault(str(s["cell"]), []).append((int(entry["episodes"]), s))
    last = plan["rungs"] - 1
    for name, points in curves.items():
        xs = [x for x, _ in points]
        ys = [np.nan if s["iqm"] is None else s["iqm"] for _, s in points]
        top = len(points) - 1 == last
        color = CHOSEN if name == ranking.chosen else ("C0" if top else "0.55")
        ax.plot(xs, ys, "-", color=color, lw=1.6 if top else 0.8, alpha=0.9 if top else 0.5, zorder=3 if top else 2)
        ax.plot(xs[-1], ys[-1], "o" if top else "x", color=color, ms=5, zorder=4)
    for x in plan["episodes"]:
        ax.axvline(x, color="0.8", lw=0.8, zorder=1)
    ax.axhline(spec.solved_length, color="k", ls=":", lw=0.9)
    sign = "≥" if spec.length_goal == "max" else "≤"
    handles = [Line2D([], [], color=CHOSEN, marker="o", lw=1.6, label=f"chosen ({ranking.how_chosen})"),
               Line2D([], [], color="C0", marker="o", lw=1.6, label="reached the full budget"),
               Line2D([], [], color="0.55", marker="x", lw=0.8, label="stopped at this rung"),
               Line2D([], [], color="k", ls=":", lw=0.9,
                      label=f"solved: 100-episode mean {sign} {spec.solved_length:g}")]
    ax.set_xscale("log")
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xticks(plan["episodes"], labels=[str(x) for x in plan["episodes"]])
    ax.set(xlabel="episodes trained (rung budget, log scale)", ylabel="converged episode length (steps)",
           ylim=(0, spec.max_episode_steps * 1.05))
    ax.set_title(f"{display_name(sweep.algo)} on {sweep.env}: successive halving (ETA {plan['eta']}, "
                 f"{' -> '.join(map(str, plan['survivors']))} cells)\nIQM over a cell's runs of the mean of its "
                 f"last 100 episodes so far, at each rung (from {ranking.source})", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(handles=handles, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    return fig


def _grid_axis(sweep: Sweep, key: str) -> list[str]:
    """A key's value labels in ascending order (numbers) or in the spec's order."""
    values = list(dict.fromkeys(v[key] for v in sweep.cell_values.values()))
    if all(as_number(v) is not None for v in values):
        values = sorted(values, key=as_number)
    return list(dict.fromkeys(value_label(v) for v in values))


def heatmap_figure(sweep: Sweep, ranking: Ranking | None = None) -> Figure:
    """IQM of converged length per cell of a two-key grid, annotated (IQM and CI), chosen/preset outlined."""
    if len(sweep.axes) != 2:
        raise ValueError(f"a heatmap needs a grid over two keys, not {len(sweep.axes)}")
    ranking = read_ranking(sweep) if ranking is None else ranking
    scores, chosen = ranking.scores, ranking.chosen
    key_y, key_x = sweep.axes
    ys, xs = _grid_axis(sweep, key_y), _grid_axis(sweep, key_x)
    where = {name: (ys.index(value_label(v[key_y])), xs.index(value_label(v[key_x])))
             for name, v in sweep.cell_values.items()}
    iqm = np.full((len(ys), len(xs)), np.nan)
    for name, (i, j) in where.items():
        iqm[i, j] = scores.loc[name, "iqm"]
    spec = sweep.env_spec
    fig = Figure(figsize=(1.2 * len(xs) + 2.8, 0.75 * len(ys) + 2.0), layout="constrained")
    ax = fig.subplots()
    cmap = "viridis" if spec.length_goal == "max" else "viridis_r"  # bright is better on either env
    image = ax.imshow(np.ma.masked_invalid(iqm), cmap=cmap, origin="lower", aspect="auto",
                      vmin=np.nanmin(iqm) if np.isfinite(iqm).any() else 0,
                      vmax=np.nanmax(iqm) if np.isfinite(iqm).any() else 1)
    for name, (i, j) in where.items():
        s = scores.loc[name]
        text = "no score" if np.isnan(s["iqm"]) else f"{s['iqm']:.1f}\n[{s['iqm_low']:.0f}, {s['iqm_high']:.0f}]"
        shade = image.norm(s["iqm"]) if np.isfinite(s["iqm"]) else 0.0
        dark = shade < 0.6 if spec.length_goal == "max" else shade > 0.4
        ax.text(j, i, text, ha="center", va="center", fontsize=7.5, color="w" if dark else "k")
    i, j = where[chosen]
    ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, ec=CHOSEN, lw=2.2, clip_on=False, zorder=3))
    handles = [Patch(fill=False, ec=CHOSEN, lw=2.2, label=f"chosen ({ranking.how_chosen})")]
    py, px = (value_label(sweep.preset_value(k)) for k in (key_y, key_x))
    if py in ys and px in xs:
        ax.add_patch(Rectangle((xs.index(px) - 0.45, ys.index(py) - 0.45), 0.9, 0.9, fill=False, ec="w",
                               ls="--", lw=1.4))
        handles.append(Patch(fill=False, ec="0.4", ls="--", lw=1.4,
                             label=f"preset ({sweep.spec.get('preset') or 'default'})"))
    ax.set_xticks(range(len(xs)), labels=xs)
    ax.set_yticks(range(len(ys)), labels=ys)
    ax.set(xlabel=key_x, ylabel=key_y)
    ax.set_title(f"{display_name(sweep.algo)} on {sweep.env}: IQM of converged length [95% CI]\n(bright: better)",
                 fontsize=9)
    fig.colorbar(image, ax=ax, label="IQM of converged length (steps)")
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(0, -0.14), ncol=2, fontsize=7, frameon=False)
    return fig


def top_cells(sweep: Sweep, scores: pd.DataFrame, chosen: str, top: int = TOP_CELLS) -> list[str]:
    """The `top` best-ranked cells with finite runs, and the chosen cell if it is not among them."""
    ranked = [c for c in scores.index if scores.loc[c, "runs_finite"] > 0][:top]
    return ranked + ([chosen] if chosen not in ranked else [])


def top_curves_figure(sweep: Sweep, ranking: Ranking | None = None, top: int = TOP_CELLS, band: str = "std") -> Figure:
    """Learning curves (mean length per episode over runs, band) of the top cells, from cells/<name>/."""
    ranking = read_ranking(sweep) if ranking is None else ranking
    scores, chosen = ranking.scores, ranking.chosen
    series = []
    for cell in top_cells(sweep, scores, chosen, top):
        mark = " (chosen)" if cell == chosen else ""
        label = f"#{scores.loc[cell, 'rank']} {cell}{mark}: IQM {scores.loc[cell, 'iqm']:.1f}"
        series.append((label, results.load(sweep.cell_dir(cell))))
    return curves_figure(series, band,
                         f"{display_name(sweep.algo)} on {sweep.env}: top {len(series)} cells of the sweep")


def plot_sweep(path: str | PathLike, out_dir: str | PathLike, band: str = "std",
               top: int = TOP_CELLS) -> list[tuple[str, list[Path]]]:
    """Every sweep figure of the folder `path` into `out_dir`: (title, [png, pdf]) for each."""
    return draw_sweep(load_sweep(path), out_dir, band, top)


def draw_sweep(sweep: Sweep, out_dir: str | PathLike, band: str = "std", top: int = TOP_CELLS,
               ranking: Ranking | None = None) -> list[tuple[str, list[Path]]]:
    """`plot_sweep` of a loaded sweep (ranking.json read once if `ranking` is not given)."""
    ranking = read_ranking(sweep) if ranking is None else ranking
    out, stem = Path(out_dir), slug(f"sweep_{sweep.path.name}")
    figures = [(f"Sensitivity to {key}", sensitivity_figure(sweep, key, ranking), f"{stem}_sensitivity_{slug(key)}")
               for key in sweep.axes]
    if len(sweep.axes) == 2 and sweep.spec.get("mode", "grid") == "grid":
        figures.append((f"IQM over the {' x '.join(sweep.axes)} grid", heatmap_figure(sweep, ranking),
                        f"{stem}_heatmap"))
    if sweep.halving:
        figures.append(("Successive halving: every cell at every rung", rungs_figure(sweep, ranking),
                        f"{stem}_rungs"))
    figures.append(("Learning curves of the top cells", top_curves_figure(sweep, ranking, top, band),
                    f"{stem}_curves_top"))
    return [(title, save_figure(fig, out / name)) for title, fig, name in figures]
