"""Sweep scores on hand-computed values, and the confirm phase's keys disjoint from the search's."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from gymlab.stats import core as stats
from gymlab.stats import sweep_scores as sweep_score


def rows_of(cells: dict[str, list[float]], solved=None, finite=None) -> pd.DataFrame:
    frames = []
    for name, values in cells.items():
        n = len(values)
        frames.append(pd.DataFrame({"cell": name, "phase": "search", "run": np.arange(n),
                                    "converged_mean": values, "mean_all": np.asarray(values) / 2,
                                    "solved": (solved or {}).get(name, [True] * n),
                                    "episodes_to_solve": 100.0, "finite": (finite or {}).get(name, [True] * n)}))
    return pd.concat(frames, ignore_index=True)


def test_iqm_is_the_mean_of_the_middle_half():
    assert stats.iqm(np.arange(1.0, 9.0)) == pytest.approx(4.5)  # mean of 3, 4, 5, 6
    assert stats.iqm(np.array([0.0, 10.0, 10.0, 1000.0])) == pytest.approx(10.0)


def test_cell_scores_and_ranking():
    rows = rows_of({"a": [1, 2, 3, 4, 5, 6, 7, 8], "b": [0, 10, 10, 10, 10, 10, 10, 1000]},
                   solved={"a": [True] * 6 + [False] * 2}, finite={"b": [True] * 7 + [False]})
    cells = [{"name": "a", "values": {"lr": 1e-3}}, {"name": "b", "values": {"lr": 2e-3}}]
    up = sweep_score.rank_cells(rows, cells, higher_is_better=True)
    assert [s["cell"] for s in up] == ["b", "a"] and [s["rank"] for s in up] == [1, 2]
    b, a = up
    assert b["iqm"] == pytest.approx(10.0) and b["mean"] == pytest.approx(1060 / 8)  # the outlier moves the mean only
    assert a["iqm"] == pytest.approx(4.5) and a["mean_all"] == pytest.approx(2.25)
    assert a["frac_unsolved"] == pytest.approx(0.25) and b["frac_nonfinite"] == pytest.approx(0.125)
    lo, hi = a["iqm_ci"]
    assert lo < 4.5 < hi and a["iqm_ci"] == sweep_score.rank_cells(rows, cells, True)[1]["iqm_ci"]  # seeded
    down = sweep_score.rank_cells(rows, cells, higher_is_better=False)  # Acrobot: shorter is better
    assert [s["cell"] for s in down] == ["a", "b"]


@pytest.mark.slow
def test_confirmation_reports_the_best_and_its_probability_of_improvement():
    rows = rows_of({"a": [3.0, 4.0], "b": [1.0, 3.0]})
    cells = [{"name": "a", "values": {}}, {"name": "b", "values": {}}]
    conf = sweep_score.confirmation(rows, cells, higher_is_better=True)
    # pairs (a, b): 3>1, 3=3 (half), 4>1, 4>3 -> 3.5 / 4
    assert conf["confirmed_best"] == "a" and conf["runner_up"] == "b"
    assert conf["prob_improvement"] == pytest.approx(0.875)
    lo, hi = conf["prob_improvement_ci"]
    assert 0 <= lo <= 0.875 <= hi <= 1
    single = sweep_score.confirmation(rows[rows["cell"] == "a"], cells[:1], True)
    assert single["runner_up"] is None and single["prob_improvement"] is None


def test_run_rows_from_records():
    records = pd.DataFrame({"run": np.repeat([0, 1], 150), "episode": np.tile(np.arange(150), 2),
                            "length": np.concatenate([np.full(150, 200), np.arange(150)]),
                            "finite": np.concatenate([np.ones(150, bool), np.r_[np.ones(149, bool), False]])})
    rows = sweep_score.run_rows(records, "CartPole-v0", "lr=0.001", "search", {"lr": 1e-3, "hidden": [64, 64]})
    assert list(rows["converged_mean"]) == [200.0, np.arange(50, 150).mean()]
    assert list(rows["mean_all"]) == [200.0, np.arange(150).mean()]
    assert list(rows["solved"]) == [True, False] and rows["episodes_to_solve"][0] == 100.0
    assert math.isnan(rows["episodes_to_solve"][1]) and list(rows["finite"]) == [True, False]
    assert list(rows["hidden"]) == ["64x64", "64x64"] and list(rows["lr"]) == [1e-3, 1e-3]


@pytest.mark.slow
def test_confirm_runs_use_keys_disjoint_from_the_search_keys(tmp_path):
    from gymlab.configs import algorithms
    from gymlab.configs.experiment import parse_set
    from gymlab.store import results
    from gymlab.sweeps import run as sweep

    made = sweep.run_sweep("reinforce", "CartPole-v0", tmp_path / "s", grid={"lr_policy": ["1e-3", "3e-3"]},
                           overrides=parse_set(["hidden=8", "chunk_episodes=2"]) + [("runs", "2"), ("episodes", "2")],
                           confirm=2, progress=False, quiet=True)
    spec, rows = made["spec"], made["rows"]
    conf = results.load(tmp_path / "s" / "confirm" / "lr_policy=0.001").config
    assert conf["seed"] == sweep.confirm_seed(spec) != spec["seed"]
    search_keys = {tuple(k) for k in np.asarray(algorithms.run_keys(spec["seed"], spec["runs"]))}
    confirm_keys = {tuple(k) for k in np.asarray(algorithms.run_keys(conf["seed"], conf["runs"]))}
    assert not search_keys & confirm_keys
    assert set(rows["phase"]) == {"search", "confirm"} and len(rows) == 8
    assert made["ranking"]["confirm"]["confirmed_best"] in {"lr_policy=0.001", "lr_policy=0.003"}
    assert (tmp_path / "s" / "ranking.json").is_file()
