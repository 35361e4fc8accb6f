"""Successive halving's plan and selection rule, without training: the rung budgets and their refusals,
which cells each rung keeps, and the order of the final ranking."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from sweep_helpers import assert_refused

from gymlab.errors import ExperimentError
from gymlab.stats import sweep_scores
from gymlab.sweeps import spec as sweep_spec

CELLS = [{"name": f"c{i}", "values": {"lr": i}} for i in range(7)]


def rows(scores: dict[str, list[float]], rung: int) -> pd.DataFrame:
    """Rung rows: each cell's runs with these converged means (mean_all a little lower)."""
    return pd.DataFrame([{"cell": c, "phase": "rungs", "run": r, "converged_mean": x, "mean_all": x - 1,
                          "solved": x >= 195, "episodes_to_solve": None, "finite": True, "rung": rung}
                         for c, xs in scores.items() for r, x in enumerate(xs)])


def test_plan_rounds_rung_budgets_to_whole_chunks_and_counts_survivors():
    plan = sweep_spec.halving_plan(3, 3, 500, 50, 27)
    assert plan == {"eta": 3, "rungs": 3, "episodes": [50, 150, 500], "survivors": [27, 9, 3]}
    assert sweep_spec.halving_plan(2, 4, 16, 2, 5)["episodes"] == [2, 4, 8, 16]
    assert sweep_spec.halving_plan(2, 2, 10, 2, 5)["survivors"] == [5, 3]
    assert sweep_spec.halving_plan(0, None, 500, 50, 27) is None


@pytest.mark.parametrize("eta, rungs, episodes, chunk, says", [
    (1, 3, 500, 50, "ETA of at least 2"),
    (3, 1, 500, 50, "--rungs must be at least 2"),
    (0, 3, 500, 50, "--rungs needs --halving"),
    (3, 3, 8, 1, "cannot make 3 rungs"),
    (3, 3, 300, 50, "not a multiple of chunk_episodes"),
])
def test_plans_that_cannot_work_are_refused(eta, rungs, episodes, chunk, says):
    with pytest.raises(ExperimentError, match=says):
        sweep_spec.halving_plan(eta, rungs, episodes, chunk, 27)


@pytest.mark.parametrize("args, says", [
    (["--halving", "3", "--rungs", "3", "--confirm", "2"], "at most the 1 cells that reach the last rung"),
    (["--rungs", "2"], "--rungs needs --halving ETA"),
    (["--halving", "1"], "ETA of at least 2"),
])
def test_bad_halving_options_are_one_line_and_exit_2(args, says, capsys, tmp_path):
    base = ["sweep", "reinforce", "CartPole-v0", "--grid", "lr_policy=1e-3,2e-3,3e-3", "--runs", "2",
            "--episodes", "18", "--set", "chunk_episodes=2", "--quiet"]
    assert_refused([*base, *args], says, capsys, tmp_path / "out")


def test_each_rung_keeps_the_best_ceil_n_over_eta_and_the_last_keeps_all():
    plan = {"eta": 3, "rungs": 3, "episodes": [2, 6, 18], "survivors": [7, 3, 1]}
    first = rows({f"c{i}": [10.0 * i, 10.0 * i + 2] for i in range(7)}, 0)  # c6 best, then c5, c4
    second = rows({"c4": [200, 200], "c5": [50, 60], "c6": [100, 100]}, 1)
    third = rows({"c4": [190, 199]}, 2)
    selection = sweep_scores.rung_selection(pd.concat([first, second, third]), CELLS, True, plan)
    assert [s["kept"] for s in selection] == [["c4", "c5", "c6"], ["c4"], ["c4"]]
    assert [s["episodes"] for s in selection] == [2, 6, 18]
    assert [c["cell"] for c in selection[1]["cells"]] == ["c4", "c6", "c5"]  # ranked on rung 1's own rows
    # with rows of rung 0 only, the rule gives rung 0's survivors (what the sweep continues)
    assert sweep_scores.rung_selection(first, CELLS, True, plan)[-1]["kept"] == ["c4", "c5", "c6"]


@pytest.mark.parametrize("by", ["iqm", "mean"])
def test_selections_without_cis_are_the_selections_with_them(by):
    # the sweep selects without bootstrap CIs (halving.search); the report's selections have them
    plan = {"eta": 3, "rungs": 2, "episodes": [2, 6], "survivors": [7, 3]}
    rng = np.random.default_rng(5)
    first = rows({f"c{i}": list(rng.uniform(20, 200, 4).round()) for i in range(7)}, 0)
    with_cis = sweep_scores.rung_selection(first, CELLS, True, plan, by)
    without = sweep_scores.rung_selection(first, CELLS, True, plan, by, cis=False)
    assert [s["kept"] for s in without] == [s["kept"] for s in with_cis]
    assert [c["cell"] for c in without[0]["cells"]] == [c["cell"] for c in with_cis[0]["cells"]]
    assert all(c["iqm"] == w["iqm"] and c["mean"] == w["mean"] and np.isnan(c["iqm_ci"]).all()
               for c, w in zip(without[0]["cells"], with_cis[0]["cells"]))


def test_lower_is_better_keeps_the_shortest_episodes():
    plan = {"eta": 2, "rungs": 2, "episodes": [2, 4], "survivors": [4, 2]}
    first = rows({"c0": [500, 500], "c1": [90, 95], "c2": [120, 110], "c3": [80, 400]}, 0)
    assert sweep_scores.rung_selection(first, CELLS[:4], False, plan)[0]["kept"] == ["c1", "c2"]


def test_final_ranking_puts_later_rungs_first_and_marks_each_cell_with_its_rung():
    plan = {"eta": 3, "rungs": 3, "episodes": [2, 6, 18], "survivors": [7, 3, 1]}
    every = pd.concat([rows({f"c{i}": [10.0 * i, 10.0 * i] for i in range(7)}, 0),
                       rows({"c4": [200, 200], "c5": [50, 60], "c6": [100, 100]}, 1), rows({"c4": [150, 150]}, 2)])
    ranking = sweep_scores.halving_ranking(every, CELLS, True, plan)
    assert [(c["cell"], c["rung"], c["episodes"], c["rank"]) for c in ranking["cells"]] == [
        ("c4", 2, 18, 1), ("c6", 1, 6, 2), ("c5", 1, 6, 3),
        ("c3", 0, 2, 4), ("c2", 0, 2, 5), ("c1", 0, 2, 6), ("c0", 0, 2, 7)]
    assert ranking["cells"][0]["iqm"] == 150  # scored at the rung it reached, not at an earlier one
    assert ranking["halving"] == plan and [r["kept"] for r in ranking["rungs"]] == [["c4", "c5", "c6"], ["c4"],
                                                                                     ["c4"]]


def test_ties_go_to_the_faster_learner():
    tied = pd.DataFrame([{"cell": c, "run": r, "converged_mean": 200.0, "mean_all": m, "solved": True,
                          "finite": True} for c, m in (("slow", 120.0), ("fast", 160.0)) for r in range(3)])
    cells = [{"name": "slow", "values": {}}, {"name": "fast", "values": {}}]
    assert [s["cell"] for s in sweep_scores.rank_cells(tied, cells, True)] == ["fast", "slow"]


def test_rank_by_mean_counts_the_runs_that_iqm_sets_aside():
    # "stuck": 3 of 4 runs at 200, one that never learned; "steady": all four at 190
    rows4 = rows({"stuck": [200, 200, 200, 10], "steady": [190, 190, 190, 190]}, 0)
    cells = [{"name": "stuck", "values": {}}, {"name": "steady", "values": {}}]
    assert [s["cell"] for s in sweep_scores.rank_cells(rows4, cells, True)] == ["stuck", "steady"]
    assert [s["cell"] for s in sweep_scores.rank_cells(rows4, cells, True, by="mean")] == ["steady", "stuck"]
    plan = {"eta": 2, "rungs": 2, "episodes": [2, 4], "survivors": [2, 1]}
    ranking = sweep_scores.halving_ranking(rows4, cells, True, plan, by="mean")
    assert ranking["rank_by"] == "mean" and ranking["rungs"][0]["kept"] == ["steady"]
    assert "rank_by" not in sweep_scores.search_ranking(rows4, cells, True)  # the default is not written


def test_an_unknown_rank_by_is_refused(capsys, tmp_path):
    assert_refused(["sweep", "reinforce", "CartPole-v0", "--grid", "lr_policy=1e-3,2e-3", "--rank-by", "median",
                    "--quiet"], "--rank-by takes iqm or mean", capsys, tmp_path / "out")


@pytest.mark.parametrize("higher_is_better", [True, False])
def test_a_cell_without_a_score_ranks_last_in_either_direction(higher_is_better):
    scored = rows({"good": [100, 110], "bad": [150, 160]}, 0)  # "empty" has no rows: NaN scores
    cells = [{"name": n, "values": {}} for n in ("empty", "good", "bad")]
    ranked = [s["cell"] for s in sweep_scores.rank_cells(scored, cells, higher_is_better, cis=False)]
    assert ranked == (["bad", "good", "empty"] if higher_is_better else ["good", "bad", "empty"])
    table = sweep_scores.format_ranking({"cells": sweep_scores.rank_cells(scored, cells, True, cis=False)})
    assert "[nan, nan]" in table and "inf" not in table  # a missing CI is shown as missing
