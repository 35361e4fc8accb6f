"""`gymlab reproduce` end to end at a tiny scale, then `plot` and `report` on the folders it saved."""

import importlib.util
import json
import sys
from pathlib import Path

import pandas as pd
import pytest
import yaml
from typer.testing import CliRunner

from gymlab.cli import app
from gymlab.faithfulness import validate
from gymlab.stats import claims
from gymlab.store import files as _io
from gymlab.workflows.reproduce import ABLATION_PLAN, SEARCH_PLAN, STUDY_PLAN

sys.path.insert(0, str(Path(__file__).parent / "experiments"))
from exp_helpers import assert_events_match_records, assert_same_results  # noqa: E402

pytestmark = pytest.mark.slow  # a module-wide fixture trains for many seconds

STUDY_NUMBERS = ("197.564", "93.395", "198.7285", "95.1725")


@pytest.fixture(scope="module", autouse=True)
def two_parity_cases():
    """The faithfulness record's update parity on one case per algorithm (tests/reference runs them all)."""
    if importlib.util.find_spec("torch") is None:
        yield
        return
    from gymlab.faithfulness import parity

    dqn, reinforce = parity.dqn_cases()[:1], parity.reinforce_cases()[:1]
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(parity, "dqn_cases", lambda: dqn)
        mp.setattr(parity, "reinforce_cases", lambda: reinforce)
        yield


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    result = CliRunner().invoke(app, ["reproduce", "--out", str(out), "--runs", "2", "--ablation-runs", "1",
                                      "--episodes", "4", "--quiet"])
    assert result.exit_code == 0, result.output
    return out


def test_every_experiment_folder_is_complete(reproduced):
    folders = [reproduced / p.folder for p in STUDY_PLAN] + [reproduced / "ablations" / p.folder for p in ABLATION_PLAN]
    for folder in folders:
        meta = json.loads((folder / "metadata.json").read_text())
        assert meta["status"] == "complete", folder
        records = pd.read_parquet(folder / "records.parquet")
        runs = 1 if folder.parent.name == "ablations" else 2
        assert sorted(records["run"].unique()) == list(range(runs))
        assert (records.groupby("run")["episode"].count() == 4).all()
        assert (folder / "params" / "run_000.safetensors").is_file()
        assert not (folder / "checkpoint").exists()


def test_figures_and_both_reports(reproduced):
    figures = reproduced / "figures"
    for p in STUDY_PLAN:  # (a) and (b) of each experiment, as PNG and PDF
        assert (list(figures.glob(f"curves_{p.algo}_{p.env}_*.png"))
                and list(figures.glob(f"curves_{p.algo}_{p.env}_*.pdf")))
    for env in ("CartPole-v0", "Acrobot-v1"):
        assert (figures / f"compare_{env}.png").is_file() and (figures / f"compare_{env}.pdf").is_file()
    assert list(figures.glob("ablation_*.png"))
    md = (reproduced / "report.md").read_text()
    html = (reproduced / "report.html").read_text()
    for number in STUDY_NUMBERS:
        assert number in md and number in html
    assert "## Ablation" in md and "gamma=0.99" in md
    assert "gymlab reproduce" in md or "Reproduce" in md
    assert 'src="http' not in html and "data:image/png;base64," in html
    summary = json.loads((reproduced / "summary.json").read_text())
    assert len(summary["experiments"]) == 4


def test_the_study_searches_are_sweep_folders_whose_study_cell_is_the_study_experiment(reproduced):
    for algo, env, _, rates in SEARCH_PLAN:
        folder = reproduced / "searches" / f"{algo}-{env}-alpha"
        rows = pd.read_parquet(folder / "sweep.parquet")
        assert len(rows) == len(rates) * 2 and (rows["lr_policy"] == rows["lr_value"]).all()
        assert sorted(rows["lr_policy"].unique()) == sorted(rates)
        for rate in rates:
            cell = folder / "cells" / f"lr_policy=lr_value={rate:g}"
            assert (pd.read_parquet(cell / "records.parquet").groupby("run")["episode"].count() == 4).all()
            agent = yaml.safe_load((cell / "config.yaml").read_text())["agent"]
            assert agent["lr_policy"] == agent["lr_value"] == pytest.approx(rate)
        study_rate = 8e-4 if env == "Acrobot-v1" else 1e-3  # the study's value: same config and run keys
        study_cell = f"lr_policy=lr_value={study_rate:g}"
        assert_same_results(folder / "cells" / study_cell, reproduced / f"{algo}-{env}")
        # ... copied from the study experiment, not trained again: the search trained the other cells only
        trained = [c for g in (folder / "groups").glob("search-g*")
                   for c in json.loads((g / "metadata.json").read_text())["cells"]]
        assert study_cell not in trained and len(trained) == len(rates) - 1


def test_a_search_cell_trained_without_the_copied_study_cell_equals_gymlab_train(reproduced, tmp_path):
    """The cells trained beside a copied one are the same bits as each trained alone."""
    from gymlab.configs.experiment import ExperimentConfig
    from gymlab.experiments.runner import run_experiment

    algo, env, _, rates = SEARCH_PLAN[0]
    cell = reproduced / "searches" / f"{algo}-{env}-alpha" / "cells" / f"lr_policy=lr_value={rates[0]:g}"
    cfg = ExperimentConfig.from_dict(yaml.safe_load((cell / "config.yaml").read_text()))
    assert_same_results(cell, run_experiment(cfg, tmp_path / "alone", progress=False, quiet=True))


def test_the_report_tests_the_study_reasons_and_the_budget(reproduced):
    md = (reproduced / "report.md").read_text()
    assert "## Budget sensitivity" in md and "## Sweep: REINFORCE on Acrobot-v1" in md
    assert "## The study's step-size searches: its stated reasons tested" in md
    summary = json.loads((reproduced / "summary.json").read_text())
    assert {(b["algo"], b["env"]) for b in summary["budget"]} == {(p.algo, p.env) for p in STUDY_PLAN}
    # 4 episodes a run leave a single budget: each budget figure is left out, with the line saying why
    why = "its runs have 4 episodes, no more than the 100-episode window (a single budget)"
    assert all(b["left_out"] == why for b in summary["budget"]) and md.count(f"no budget figure, {why}.") == 4
    reasons = summary["study_reasons"]
    assert [(r["env"], r["value"], r["reference"]) for r in reasons] == [
        (c.env, c.value, c.reference) for c in claims.CLAIMS]
    for r in reasons:
        assert r["verdict"] in ("supported", "not supported") and r["verdict"] in md
        assert all(0 <= t["p"] <= 1 for t in r["tests"].values())
    figures = reproduced / "figures"
    assert not list(figures.glob("budget_*"))
    # the tied rates are one axis: one sensitivity figure, no heatmap of a diagonal
    assert [f.name for f in figures.glob("sweep_reinforce-Acrobot-v1-alpha_*.png")] and not list(
        figures.glob("sweep_*heatmap*")) and not list(figures.glob("sweep_*sensitivity_lr_value*"))
    assert (figures / "sweep_reinforce-Acrobot-v1-alpha_sensitivity_lr_policy.png").is_file()


def test_the_faithfulness_record_and_its_section(reproduced):
    record = json.loads((reproduced / "faithfulness.json").read_text())
    assert record["optimizers"]["passed"] and len(record["optimizers"]["options"]) == 20
    if importlib.util.find_spec("torch") is not None:
        assert record["parity"]["status"] == "measured" and {c["algo"] for c in record["parity"]["cases"]} == {
            "dqn", "reinforce"} and record["parity"]["passed"]
    else:
        assert record["parity"]["status"] == "skipped"
    md = (reproduced / "report.md").read_text()
    section = md[md.index("## Faithfulness"):md.index("## Figures")]
    assert "every option within 1e-06" in section and "No validation results in the record" in section
    assert json.loads((reproduced / "summary.json").read_text())["faithfulness"]["optimizers_passed"] is True


def test_a_rerun_is_a_no_op_that_keeps_the_results_and_finds_validations_under_out(reproduced, tmp_path):
    """The same command again changes no result (the records' bytes) and finds a validation put under OUT
    meanwhile (its row in the report); a bad --validation is refused before anything trains."""
    records = reproduced / STUDY_PLAN[0].folder / "records.parquet"
    before = records.read_bytes()
    folder = reproduced / "validation" / "dqn-Acrobot-v1"
    folder.mkdir(parents=True)
    ours = reproduced / "dqn-Acrobot-v1"
    _io.write_json(folder / "validation.json", validate.compare_folders(ours, ours, other="pytorch"))
    try:
        result = CliRunner().invoke(app, ["reproduce", "--out", str(reproduced), "--runs", "2", "--ablation-runs",
                                          "1", "--episodes", "4", "--quiet"])
        assert result.exit_code == 0, result.output
        assert records.read_bytes() == before
        md = (reproduced / "report.md").read_text()
        assert ("| DQN, Acrobot-v1 (study) | dqn-Acrobot-v1 | PyTorch reference | 4 | 2 / 2 |" in md
                and "| 1.000 | 1.000 | agree |" in md)
    finally:
        (folder / "validation.json").unlink()
        folder.rmdir()
        folder.parent.rmdir()
    fresh = tmp_path / "fresh"
    result = CliRunner().invoke(app, ["reproduce", "--out", str(fresh), "--runs", "2", "--episodes", "4", "--quiet",
                                      "--validation", str(tmp_path / "nowhere")])
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert result.exit_code == 2 and len(lines) == 1 and "nowhere" in lines[0], result.output
    assert not fresh.exists() or not any(fresh.iterdir())


def test_a_different_plan_on_the_same_folder_is_refused(reproduced):
    result = CliRunner().invoke(app, ["reproduce", "--out", str(reproduced), "--runs", "3", "--episodes", "4",
                                      "--quiet"])
    assert result.exit_code == 2
    assert result.output.strip().startswith("error:") and len(result.output.strip().splitlines()) == 1


def test_plot_and_report_on_saved_folders(reproduced, tmp_path):
    dirs = [str(reproduced / p.folder) for p in STUDY_PLAN]
    one = CliRunner().invoke(app, ["plot", dirs[0], "--out", str(tmp_path / "one")])
    assert one.exit_code == 0, one.output
    assert list((tmp_path / "one").glob("*.png"))
    several = CliRunner().invoke(app, ["report", *dirs, "--out", str(tmp_path / "rep")])
    assert several.exit_code == 0, several.output
    assert (tmp_path / "rep" / "report.html").is_file()


def test_the_python_api_returns_every_experiment_and_writes_tensorboard(reproduced, tmp_path):
    import gymlab

    record = (reproduced / "faithfulness.json").read_bytes()
    made = gymlab.reproduce(reproduced, runs=2, ablation_runs=1, episodes=4, quiet=True, tensorboard=tmp_path / "tb",
                            faithfulness=False)
    # not measured again, but the saved record is still the report's section
    assert (reproduced / "faithfulness.json").read_bytes() == record and "## Faithfulness" in made.report_md.read_text()
    expected = [p.folder for p in STUDY_PLAN] + [f"ablations/{p.folder}" for p in ABLATION_PLAN]
    assert list(made.results) == expected and made.report_md == reproduced / "report.md"
    assert made.searches == tuple(reproduced / "searches" / f"{a}-{e}-alpha" for a, e, _, _ in SEARCH_PLAN)
    for folder, res in made.results.items():
        assert isinstance(res, gymlab.Results) and res.path == reproduced / folder
        assert_events_match_records(tmp_path / "tb" / folder, res.records)


def test_no_searches_leaves_them_out_of_the_report(reproduced):
    sweep_rows = reproduced / "searches" / "reinforce-CartPole-v0-alpha" / "sweep.parquet"
    before = sweep_rows.read_bytes()
    result = CliRunner().invoke(app, ["reproduce", "--out", str(reproduced), "--runs", "2", "--ablation-runs", "1",
                                      "--episodes", "4", "--no-searches", "--no-faithfulness", "--quiet"])
    assert result.exit_code == 0, result.output
    md = (reproduced / "report.md").read_text()
    assert "## Sweep:" not in md and "stated reasons tested" not in md and "## Budget sensitivity" in md
    assert sweep_rows.read_bytes() == before
