"""Sweep figures from synthetic sweep folders: what each figure draws, checked on its matplotlib objects."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pandas as pd
import pytest
import scipy.stats
from matplotlib.collections import PathCollection

from gymlab.plots.sweep import heatmap_figure, is_rate, plot_sweep, sensitivity_figure, top_curves_figure
from gymlab.store.sweep_folder import load_sweep

PNG_MAGIC, PDF_MAGIC = b"\x89PNG", b"%PDF"


def hand_iqms(folder, phase="search") -> pd.Series:
    """IQM (25% trimmed from each end) of each cell's runs (non-finite ones too: the sweep scores the lengths
    they played), straight from sweep.parquet."""
    rows = pd.read_parquet(folder / "sweep.parquet")
    rows = rows[rows["phase"] == phase]
    return rows.groupby("cell")["converged_mean"].apply(lambda s: scipy.stats.trim_mean(s, 0.25))


def written_iqms(folder) -> dict[str, float]:
    """The search cells' IQMs as the sweep wrote them into ranking.json."""
    return {c["cell"]: c["iqm"] for c in json.loads((folder / "ranking.json").read_text())["cells"]}


@pytest.mark.parametrize("key, values, log", [
    ("lr", [1e-4, 3e-4], True), ("lr_end", [0.0, 1e-4], False), ("tau", [1e-3, 0.1], True),
    ("gamma", [0.9, 0.99, 1.0], False), ("hidden", ["64", "128"], False), ("optimizer", ["adam", "sgd"], False),
    ("double_q", [True, False], False)])
def test_rates_are_on_a_log_axis(key, values, log):
    assert is_rate(key, values) is log


@pytest.mark.slow
def test_sensitivity_draws_iqm_runs_and_the_marks(lr_sweep):
    sweep = load_sweep(lr_sweep)
    ax = sensitivity_figure(sweep, "lr").axes[0]
    assert ax.get_xscale() == "log"
    iqm_line = next(line for line in ax.get_lines() if line.get_label().startswith("IQM"))
    lrs = [1e-4, 3e-4, 1e-3, 3e-3]
    np.testing.assert_allclose(iqm_line.get_xdata(), lrs)
    expected = hand_iqms(lr_sweep)
    np.testing.assert_allclose(iqm_line.get_ydata(), [expected[f"lr={v}"] for v in lrs])
    assert list(iqm_line.get_ydata()) == [written_iqms(lr_sweep)[f"lr={v}"] for v in lrs]  # ranking.json's, exactly
    scatters = [c for c in ax.collections if isinstance(c, PathCollection)]
    assert sum(len(c.get_offsets()) for c in scatters) == 4 * 6  # every search run
    crosses = [c for c in scatters if c.get_alpha() == 0.7]
    assert sum(len(c.get_offsets()) for c in crosses) == 2  # the non-finite runs of lr=0.003
    np.testing.assert_allclose(ax.collections[0].get_paths()[0].vertices[:, 0].min(), 1e-4)  # the CI band
    star = [line for line in ax.get_lines() if line.get_marker() == "*"]
    assert len(star) == 1 and star[0].get_xdata()[0] == pytest.approx(1e-3)  # the confirmed best
    vlines = {(line.get_linestyle(), line.get_xdata()[0]) for line in ax.get_lines() if len(set(line.get_xdata())) == 1
              and len(line.get_xdata()) == 2}
    assert ("--", 1e-4) in vlines and ("-", 1e-3) in vlines  # the preset's lr and the chosen lr
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "chosen (confirmed best): lr=0.001" in labels and "preset (study): lr=0.0001" in labels
    assert "non-finite run (scored as played)" in labels


def test_sensitivity_of_a_grid_has_one_line_per_other_value(grid_sweep):
    sweep = load_sweep(grid_sweep)
    ax = sensitivity_figure(sweep, "gamma").axes[0]
    assert ax.get_xscale() == "linear"
    lines = [line for line in ax.get_lines() if line.get_label().startswith("IQM")]
    assert [line.get_label() for line in lines] == [f"IQM, 95% CI (lr={v})" for v in ("0.0005", "0.0008", "0.001")]
    expected = hand_iqms(grid_sweep)
    for line, lr in zip(lines, ("0.0005", "0.0008", "0.001")):
        np.testing.assert_allclose(line.get_ydata(), [expected[f"lr={lr},gamma={g}"] for g in ("0.99", "1.0")])


def test_heatmap_holds_the_iqm_of_every_cell_and_outlines_the_best(grid_sweep):
    sweep = load_sweep(grid_sweep)
    ax = heatmap_figure(sweep).axes[0]
    expected = hand_iqms(grid_sweep)
    grid = np.array([[expected[f"lr={lr},gamma={g}"] for g in ("0.99", "1.0")] for lr in ("0.0005", "0.0008", "0.001")])
    np.testing.assert_allclose(ax.images[0].get_array().filled(np.nan), grid)
    texts = [t.get_text() for t in ax.texts]
    assert len(texts) == 6 and all(f"{v:.1f}" in " ".join(texts) for v in grid.ravel())
    best = np.unravel_index(np.argmin(grid), grid.shape)  # Acrobot: shorter is better
    chosen = [p for p in ax.patches if p.get_edgecolor()[:3] != (1.0, 1.0, 1.0)][0]
    assert (chosen.get_y() + 0.5, chosen.get_x() + 0.5) == best
    with pytest.raises(ValueError, match="two keys"):
        heatmap_figure(dataclasses.replace(sweep, spec={**sweep.spec, "keys": ["lr"]}))


def test_top_curves_read_the_cells_records(lr_sweep):
    fig = top_curves_figure(load_sweep(lr_sweep), top=2)
    ax_len = fig.axes[1]
    curves = [line for line in ax_len.get_lines() if line.get_label().startswith("#")]
    assert [c.get_label().split(":")[0] for c in curves] == ["#1 lr=0.001 (chosen)", "#2 lr=0.0003"]
    every = top_curves_figure(load_sweep(lr_sweep), top=4).axes[1].get_lines()
    unstable = next(line for line in every if line.get_label().startswith("#3 lr=0.003"))  # its diverged runs cost it
    assert "2 non-finite excluded" in unstable.get_label()
    records = pd.read_parquet(lr_sweep / "cells" / "lr=0.001" / "records.parquet")
    np.testing.assert_allclose(curves[0].get_ydata(), records.groupby("episode")["length"].mean())


@pytest.mark.slow
def test_plot_sweep_writes_every_figure(lr_sweep, grid_sweep, tmp_path):
    lr = plot_sweep(lr_sweep, tmp_path)
    grid = plot_sweep(grid_sweep, tmp_path)
    assert [t for t, _ in lr] == ["Sensitivity to lr", "Learning curves of the top cells"]
    assert [t for t, _ in grid] == ["Sensitivity to lr", "Sensitivity to gamma", "IQM over the lr x gamma grid",
                                    "Learning curves of the top cells"]
    for _, (png, pdf) in lr + grid:
        assert png.read_bytes()[:4] == PNG_MAGIC and pdf.read_bytes()[:4] == PDF_MAGIC
    assert (tmp_path / "sweep_grid_heatmap.png").is_file()


@pytest.mark.slow
def test_a_random_search_draws_points_with_error_bars_and_no_heatmap(grid_sweep, tmp_path):
    sweep = load_sweep(grid_sweep)
    random = dataclasses.replace(sweep, spec={**sweep.spec, "mode": "random"})
    ax = sensitivity_figure(random, "lr").axes[0]
    assert not [line for line in ax.get_lines() if line.get_label().startswith("IQM")]  # no joining line
    assert len(ax.containers) == 2  # one error-bar series per gamma
    assert [t for t, _ in plot_sweep(grid_sweep, tmp_path)][2] == "IQM over the lr x gamma grid"


def test_a_categorical_key_gets_category_positions(make_sweep, tmp_path):
    folder = make_sweep(tmp_path / "opt", "dqn", "CartPole-v0", {"optimizer": ["adam", "sgd"]},
                         lambda v: 0.9 if v["optimizer"] == "adam" else 0.4, runs=4, episodes=120,
                         base={"optimizer": "adam", "lr": 1e-4})
    ax = sensitivity_figure(load_sweep(folder), "optimizer").axes[0]
    assert ax.get_xscale() == "linear"
    assert [t.get_text() for t in ax.get_xticklabels()] == ["adam", "sgd"]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "chosen (best IQM): optimizer=adam" in labels and "preset (study): optimizer=adam" in labels
