"""The sweep section of `gymlab report` and `gymlab plot` on sweep folders; damaged sweep folders fail
in one line with exit status 2."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
import scipy.stats
import typer
import yaml
from typer.testing import CliRunner

from gymlab.cli.report import register
from gymlab.report.build import write_report
from gymlab.stats import core as stats


def written(folder) -> dict:
    """ranking.json as the sweep wrote it."""
    return json.loads((folder / "ranking.json").read_text())


def hand_scores(folder, phase="search") -> dict[str, dict]:
    """IQM, mean and the fractions of each cell over all its runs (non-finite ones too, with the lengths
    they played: the sweep's rule), computed here from sweep.parquet."""
    rows = pd.read_parquet(folder / "sweep.parquet")
    out = {}
    for cell, g in rows[rows["phase"] == phase].groupby("cell"):
        x = g["converged_mean"].to_numpy()
        out[cell] = {"iqm": scipy.stats.trim_mean(x, 0.25), "mean": x.mean(), "mean_all": g["mean_all"].mean(),
                     "unsolved": 1 - g["solved"].mean(), "nonfinite": 1 - g["finite"].mean(),
                     "finite": f"{int(g['finite'].sum())}/{len(g)}"}
    return out


def ci(value, pair) -> str:
    return f"{value:.2f} [{pair[0]:.2f}, {pair[1]:.2f}]"


@pytest.fixture(scope="module")
def lr_report(lr_sweep, tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep_report")
    md, page = write_report([lr_sweep], out)
    return md.read_text(), page.read_text(), json.loads((out / "summary.json").read_text()), out


def table_rows(md: str) -> list[list[str]]:
    """The cells of the ranking table's rows."""
    return [[c.strip() for c in line.strip("|").split(" | ")] for line in md.splitlines()
            if line.startswith("| ") and "lr=" in line]


@pytest.mark.slow
def test_the_ranking_table_shows_the_numbers_the_sweep_wrote_best_first(lr_report, lr_sweep):
    md, _, summary, _ = lr_report
    ranking, scores = written(lr_sweep), hand_scores(lr_sweep)
    rows = table_rows(md)
    assert [row[1].removesuffix(" (chosen)") for row in rows] == [c["cell"] for c in ranking["cells"]]
    for rank, (row, c) in enumerate(zip(rows, ranking["cells"]), 1):
        assert row[0] == str(rank) == str(c["rank"]) and row[3] == scores[c["cell"]]["finite"]
        assert row[4] == ci(c["iqm"], c["iqm_ci"]) and row[5] == ci(c["mean"], c["mean_ci"])
        assert row[6:] == [f"{c['mean_all']:.2f}", f"{c['frac_unsolved']:.2f}", f"{c['frac_nonfinite']:.2f}"]
        hand = scores[c["cell"]]  # every run scored, the non-finite ones with the lengths they played
        assert c["iqm"] == pytest.approx(hand["iqm"]) and c["mean"] == pytest.approx(hand["mean"])
        assert c["mean_all"] == pytest.approx(hand["mean_all"])
        assert c["frac_nonfinite"] == pytest.approx(hand["nonfinite"])
    assert scores["lr=0.003"]["nonfinite"] == pytest.approx(2 / 6)
    assert "scores from ranking.json" in md and summary["sweeps"][0]["scores_from"] == "ranking.json"
    assert [r["iqm"] for r in summary["sweeps"][0]["ranking"]] == [c["iqm"] for c in ranking["cells"]]


def test_confirmed_best_with_its_ci_and_probability_of_improvement_as_written(lr_report, lr_sweep):
    md, _, summary, _ = lr_report
    confirm = written(lr_sweep)["confirm"]
    best, runner = confirm["confirmed_best"], confirm["runner_up"]
    assert {best, runner} == {c["cell"] for c in confirm["cells"]} and confirm["k"] == 2
    hand = hand_scores(lr_sweep, "confirm")
    assert confirm["iqm"] == pytest.approx(hand[best]["iqm"]) and hand[best]["iqm"] > hand[runner]["iqm"]
    rows = pd.read_parquet(lr_sweep / "sweep.parquet").query("phase == 'confirm'")
    paired = rows.pivot(index="run", columns="cell", values="converged_mean")
    assert confirm["prob_improvement"] == pytest.approx(stats.probability_of_improvement(paired[best], paired[runner]))
    assert "Confirmed best (top cells re-run on fresh run keys" in md
    assert f"{best}, IQM {ci(confirm['iqm'], confirm['iqm_ci'])} over 6 runs" in md
    low, high = confirm["prob_improvement_ci"]
    prob = f"{confirm['prob_improvement']:.2f} [{low:.2f}, {high:.2f}]"
    assert f"P(improvement) over the runner-up {runner}: {prob}" in md
    assert "The preset's values (lr=0.0001) rank #4 of 4." in md
    sweep = summary["sweeps"][0]
    assert sweep["chosen"] == best and sweep["confirmed"] == confirm  # the confirm phase as the sweep wrote it


def test_report_embeds_the_sweep_figures(lr_report):
    md, page, _, out = lr_report
    for name in ("sweep_lr_sensitivity_lr", "sweep_lr_curves_top"):
        assert f"figures/{name}.png" in md and (out / "figures" / f"{name}.pdf").is_file()
    assert page.count("data:image/png;base64,") == 2 and "<table>" in page


@pytest.mark.slow
def test_without_a_confirm_phase_the_winners_curse_is_named(grid_sweep, tmp_path):
    md = write_report([grid_sweep], tmp_path)[0].read_text()
    assert "No confirm phase ran" in md and "winner's curse" in md
    scores = hand_scores(grid_sweep)
    best = min(scores, key=lambda c: scores[c]["iqm"])  # Acrobot: shorter is better
    assert best == written(grid_sweep)["cells"][0]["cell"]
    assert f"| 1 | {best} (chosen) |" in md and "sweep_grid_heatmap.png" in md


def test_the_numbers_are_ranking_jsons_even_where_they_differ_from_sweep_parquet(lr_sweep, tmp_path):
    folder = shutil.copytree(lr_sweep, tmp_path / "ranked")
    ranking = written(folder)
    names = ["lr=0.0001", "lr=0.0003", "lr=0.001", "lr=0.003"]
    for c in ranking["cells"]:
        i = names.index(c["cell"])
        c.update(iqm=100.0 + i, iqm_ci=[90.0 + i, 110.0 + i], mean=50.0, mean_ci=[40, 60], mean_all=30.0,
                 frac_unsolved=0.5, rank=4 - i)
    ranking["confirm"].update(confirmed_best="lr=0.003", runner_up="lr=0.001", iqm=7.0, iqm_ci=[6.0, 8.0],
                              prob_improvement=0.61, prob_improvement_ci=[0.4, 0.8])
    (folder / "ranking.json").write_text(json.dumps(ranking))
    md = write_report([folder], tmp_path / "out")[0].read_text()
    assert "| 1 | lr=0.003 (chosen) | 0.003 | 4/6 | 103.00 [93.00, 113.00] | 50.00 [40.00, 60.00] | 30.00 |" in md
    assert "scores from ranking.json" in md and "lr=0.003, IQM 7.00 [6.00, 8.00]" in md
    assert "P(improvement) over the runner-up lr=0.001: 0.61 [0.40, 0.80]" in md and "Its CI contains 0.5" in md


@pytest.mark.slow
def test_without_ranking_json_the_sweeps_own_scorer_computes_it(lr_sweep, tmp_path):
    from gymlab.stats.sweep_scores import read_ranking
    from gymlab.store.sweep_folder import load_sweep

    folder = shutil.copytree(lr_sweep, tmp_path / "unranked")
    (folder / "ranking.json").unlink()
    assert read_ranking(load_sweep(folder)).data == written(lr_sweep)  # the very dict the sweep wrote
    md = write_report([folder], tmp_path / "out")[0].read_text()
    want = write_report([lr_sweep], tmp_path / "want")[0].read_text()
    assert "scores from sweep.parquet" in md
    assert md.replace("sweep.parquet", "ranking.json").replace("unranked", "lr") == want


@pytest.mark.slow
def test_a_sweep_beside_results_folders_adds_its_section(folders, lr_sweep, tmp_path):
    md = write_report([folders[("dqn", "CartPole-v0")], lr_sweep], tmp_path)[0].read_text()
    assert md.startswith("# gymlab reproduction report") and "## Sweep: DQN on CartPole-v0 (lr)" in md
    assert "## Converged episode length: gymlab beside the study" in md


@pytest.fixture(scope="module")
def app():
    app = typer.Typer()
    register(app)
    return app


@pytest.mark.slow
@pytest.mark.parametrize("command, made", [("report", "report.html"), ("plot", "sweep_lr_sensitivity_lr.png")])
def test_cli_on_a_sweep_folder(app, lr_sweep, tmp_path, command, made):
    res = CliRunner().invoke(app, [command, str(lr_sweep), "--out", str(tmp_path / "out")])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "out" / made).is_file()


def _damage(kind: str, lr_sweep, tmp_path):
    """A copy of the sweep folder broken in one way."""
    folder = shutil.copytree(lr_sweep, tmp_path / kind)
    spec = yaml.safe_load((folder / "sweep.yaml").read_text())
    if kind == "bad-parquet":
        (folder / "sweep.parquet").write_bytes(b"PAR1 not a parquet file")
    elif kind == "no-parquet":
        (folder / "sweep.parquet").unlink()
    elif kind == "parquet-lacks-column":
        pd.read_parquet(folder / "sweep.parquet").drop(columns="converged_mean").to_parquet(folder / "sweep.parquet")
    elif kind == "parquet-unknown-cell":
        rows = pd.read_parquet(folder / "sweep.parquet")
        rows.assign(cell=np.where(rows.index == 0, "lr=9", rows["cell"])).to_parquet(folder / "sweep.parquet")
    elif kind in ("spec-lacks-keys", "spec-lacks-cells", "cell-lacks-value", "bad-yaml", "unknown-env"):
        if kind == "spec-lacks-keys":
            del spec["keys"]
        elif kind == "spec-lacks-cells":
            del spec["cells"], spec["env"]
        elif kind == "cell-lacks-value":
            spec["cells"][1]["values"] = {}
        elif kind == "unknown-env":
            spec["env"] = "Pong-v5"
        text = "keys: [unclosed\n" if kind == "bad-yaml" else yaml.safe_dump(spec)
        (folder / "sweep.yaml").write_text(text)
    elif kind == "bad-ranking":
        (folder / "ranking.json").write_text("{not json")
    elif kind == "ranking-lacks-cell":
        (folder / "ranking.json").write_text(json.dumps({"cells": []}))
    elif kind == "ranking-lacks-a-score":
        ranking = written(folder)
        del ranking["cells"][1]["iqm_ci"]
        (folder / "ranking.json").write_text(json.dumps(ranking))
    elif kind == "ranking-bad-score":
        ranking = written(folder)
        ranking["cells"][0]["iqm"] = "high"
        (folder / "ranking.json").write_text(json.dumps(ranking))
    elif kind == "ranking-confirms-no-cell":
        ranking = written(folder)
        ranking["confirm"]["confirmed_best"] = "lr=9"
        (folder / "ranking.json").write_text(json.dumps(ranking))
    elif kind == "ranking-not-an-object":
        (folder / "ranking.json").write_text("[1, 2]")
    elif kind == "missing-cell-folder":
        shutil.rmtree(folder / "cells" / "lr=0.001")
    return folder


KINDS = ["bad-parquet", "no-parquet", "parquet-lacks-column", "parquet-unknown-cell", "spec-lacks-keys",
         "spec-lacks-cells", "cell-lacks-value", "bad-yaml", "unknown-env", "bad-ranking", "ranking-lacks-cell",
         "ranking-lacks-a-score", "ranking-bad-score", "ranking-confirms-no-cell", "ranking-not-an-object",
         "missing-cell-folder"]


@pytest.mark.parametrize("command", ["plot", "report"])
@pytest.mark.parametrize("kind", KINDS)
def test_a_damaged_sweep_folder_is_one_line_and_exit_2(app, lr_sweep, tmp_path, command, kind):
    bad = _damage(kind, lr_sweep, tmp_path)
    res = CliRunner().invoke(app, [command, str(bad), "--out", str(tmp_path / "out")])
    assert res.exit_code == 2, res.output
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and str(bad) in lines[0], res.output
    assert (bad / "sweep.yaml").exists()  # nothing of the folder was touched


def test_the_gymlab_command_itself_exits_2(lr_sweep, tmp_path):
    from gymlab.cli import main

    bad = _damage("spec-lacks-keys", lr_sweep, tmp_path)
    with pytest.raises(SystemExit) as exit_:
        main(["report", str(bad), "--out", str(tmp_path / "out")])
    assert exit_.value.code == 2


@pytest.mark.slow
def test_sweep_report_reads_saved_results_only(lr_sweep, tmp_path):
    """In a fresh interpreter, a sweep report and a budget section import no agent or training code."""
    code = ("import sys; from gymlab.report.build import write_report; "
            "from gymlab.report.budget import budget_section; "
            f"write_report([{str(lr_sweep)!r}], {str(tmp_path)!r}); "
            f"budget_section([{str(lr_sweep / 'cells' / 'lr=0.001')!r}], "
            f"__import__('pathlib').Path({str(tmp_path)!r})); "
            "print(sorted(m for m in sys.modules if m.startswith(('gymlab.agents', 'gymlab.experiments.runner'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=True)
    assert out.stdout.strip() == "[]"
