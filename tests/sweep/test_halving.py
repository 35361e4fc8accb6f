"""`gymlab sweep --halving`: survivors bit for bit `gymlab train`, stopped cells kept at their rung, only
survivors computed, confirm after halving, a rerun trains nothing."""

from __future__ import annotations

import pandas as pd
import pytest
from exp_helpers import assert_same_results
from sweep_helpers import DQN_SETS, RF_SETS

from gymlab.configs.experiment import parse_set, resolve_config
from gymlab.experiments import runner
from gymlab.store import files, results
from gymlab.sweeps import run as sweep

pytestmark = pytest.mark.slow  # a module-wide fixture trains for many seconds

# 5 cells, ETA 2, 3 rungs of 2, 4 and 8 episodes: 5 -> 3 -> 2 cells
CASES = {
    "reinforce": ("lr_policy", ["1e-3", "2e-3", "4e-3", "8e-3", "1.6e-2"], RF_SETS),
    "dqn": ("lr", ["1e-3", "3e-4", "1e-4", "3e-3", "1e-2"], DQN_SETS),
}


def halved(algo, out, **kw):
    key, values, extra = CASES[algo]
    sets = parse_set(extra) + [("runs", "2"), ("episodes", "8")]
    return sweep.run_sweep(algo, "CartPole-v0", out, grid={key: values}, overrides=sets, halving=2, rungs=3,
                           progress=False, quiet=True, **kw), sets


@pytest.fixture(scope="module", params=sorted(CASES))
def swept(request, tmp_path_factory):
    out = tmp_path_factory.mktemp(f"halving-{request.param}")
    made, sets = halved(request.param, out, confirm=2)
    return request.param, sets, out, made


def test_cells_hold_the_budget_of_the_rung_they_reached_and_equal_train(swept, tmp_path):
    algo, sets, out, made = swept
    key = CASES[algo][0]
    reached = {c["cell"]: c for c in made["ranking"]["cells"]}
    assert sorted(c["episodes"] for c in reached.values()) == [2, 2, 4, 8, 8]
    for name, entry in reached.items():
        folder = out / "cells" / name
        assert results.load(folder).records.groupby("run")["episode"].max().tolist() == [entry["episodes"] - 1] * 2
        if entry["rung"] == 1:
            continue  # a survivor (rung 2) and a cell stopped at rung 0 are enough to compare
        value = str(entry["values"][key])
        cfg = resolve_config(algo, "CartPole-v0", overrides=sets + [(key, value), ("episodes", entry["episodes"])])
        runner.run_experiment(cfg, tmp_path / name, progress=False, quiet=True)
        assert results.load(folder).config == cfg.to_dict()
        assert_same_results(tmp_path / name, folder)


def test_only_survivors_are_computed(swept):
    _, _, out, made = swept
    runs_per_group = {g.name: files.load_yaml_config(g / "config.yaml")["runs"]
                      for g in sorted((out / "groups").iterdir())}
    assert runs_per_group == {"search-r0-g0": 10, "search-r1-g0": 6, "search-r2-g0": 4, "confirm-g0": 4}
    kept = [r["kept"] for r in made["ranking"]["rungs"]]
    assert [len(k) for k in kept] == [3, 2, 2] and set(kept[1]) <= set(kept[0])
    assert made["ranking"]["halving"]["survivors"] == [5, 3, 2]


def test_rows_say_the_rung_of_every_score(swept):
    _, _, out, made = swept
    rows = pd.read_parquet(out / "sweep.parquet")
    search = rows[rows["phase"] == "search"]
    assert len(search) == 10 and search.groupby("cell").size().eq(2).all()  # one row per (cell, run)
    episodes = {c["cell"]: c["episodes"] for c in made["ranking"]["cells"]}
    assert search.set_index("cell")["episodes"].to_dict() == episodes
    every = rows[rows["phase"] == "rungs"]
    assert every.groupby("rung")["cell"].nunique().tolist() == [5, 3, 2]
    # a survivor's rung-0 row is scored on its first 2 episodes only
    survivor = made["ranking"]["cells"][0]["cell"]
    early = every[(every["cell"] == survivor) & (every["rung"] == 0)].sort_values("run")
    records = results.load(out / "cells" / survivor).records
    first_two = records[records["episode"] < 2].groupby("run")["length"].mean().to_numpy()
    assert early["mean_all"].to_numpy().tolist() == first_two.tolist()


def test_confirm_after_halving_reruns_the_cells_that_reached_the_full_budget(swept):
    _, _, out, made = swept
    conf = made["ranking"]["confirm"]
    survivors = made["ranking"]["rungs"][-1]["kept"]
    assert sorted(c["cell"] for c in conf["cells"]) == sorted(survivors)
    for name in survivors:
        assert results.load(out / "confirm" / name).records["episode"].max() == 7


def test_rerun_trains_nothing_and_gives_the_same_table(swept, monkeypatch):
    algo, _, out, made = swept
    from gymlab.configs import algorithms

    monkeypatch.setattr(algorithms, "batched", lambda t: pytest.fail("trained again"))
    again, _ = halved(algo, out, confirm=2)
    assert again["rows"].equals(made["rows"]) and again["ranking"] == made["ranking"]


def test_report_figures_and_a_ranking_recomputed_from_sweep_parquet_show_the_rungs(swept, tmp_path):
    import json
    import shutil

    from gymlab.report.build import write_report
    from gymlab.stats.sweep_scores import read_ranking
    from gymlab.store.sweep_folder import load_sweep

    _, _, out, made = swept
    copy = tmp_path / "no-ranking"
    shutil.copytree(out, copy)
    (copy / "ranking.json").unlink()
    recomputed = read_ranking(load_sweep(copy))
    assert recomputed.source == "sweep.parquet"
    assert recomputed.data == json.loads((out / "ranking.json").read_text())
    assert recomputed.scores["episodes"].tolist() == [c["episodes"] for c in made["ranking"]["cells"]]
    write_report([out], tmp_path / "report")
    text = (tmp_path / "report" / "report.md").read_text()
    assert "rung (episodes)" in text and "Successive halving (ETA 2, 3 rungs)" in text
    assert (tmp_path / "report" / "figures" / f"sweep_{out.name}_rungs.png").stat().st_size > 10_000
