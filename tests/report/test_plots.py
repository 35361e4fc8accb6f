"""Figures from small synthetic results folders: one folder, a comparison, an ablation."""

from __future__ import annotations

import pytest

from gymlab.errors import GymlabError
from gymlab.plots.figures import figure_plan, plot_folders
from gymlab.store.labels import varying_values
from gymlab.store.results import load_all

PNG_MAGIC, PDF_MAGIC = b"\x89PNG", b"%PDF"


def test_one_folder_gives_one_figure_as_png_and_pdf(folders, tmp_path):
    paths = plot_folders([folders[("dqn", "CartPole-v0")]], tmp_path / "out")
    assert [p.suffix for p in paths] == [".png", ".pdf"]
    assert paths[0].read_bytes()[:4] == PNG_MAGIC and paths[1].read_bytes()[:4] == PDF_MAGIC


@pytest.mark.slow
def test_several_folders_add_one_comparison_per_env(folders, tmp_path):
    paths = plot_folders(list(folders.values()), tmp_path / "out", band="se")
    names = {p.stem for p in paths}
    assert {"compare_CartPole-v0", "compare_Acrobot-v1"} <= names
    assert len(paths) == 2 * (4 + 2) and all(p.stat().st_size > 1000 for p in paths)


def test_folders_of_one_algo_and_env_make_an_ablation_labelled_by_config(make_folder, tmp_path):
    dirs = [make_folder(tmp_path / f"lr{i}", "reinforce", "CartPole-v0", agent={"lr": lr, "hidden": 64}, runs=2,
                        episodes=30) for i, lr in enumerate((1e-3, 5e-4))]
    plan = figure_plan(load_all(dirs))
    stem, _, series = plan[-1]
    assert stem == "ablation_reinforce_CartPole-v0"
    assert [label for label, _ in series] == ["agent.lr=0.001", "agent.lr=0.0005"]
    paths = plot_folders(dirs, tmp_path / "out", band="ci")
    assert any(p.name == "ablation_reinforce_CartPole-v0.pdf" for p in paths)


def test_varying_values_are_flattened_and_only_varying():
    diffs = varying_values([{"env": "a", "agent": {"lr": 1, "h": 2}}, {"env": "a", "agent": {"lr": 3, "h": 2}}])
    assert diffs == [{"agent.lr": 1}, {"agent.lr": 3}]


def test_a_bad_band_is_refused(folders, tmp_path):
    with pytest.raises(ValueError, match="band"):
        plot_folders([folders[("dqn", "Acrobot-v1")]], tmp_path, band="iqr")


def test_no_folder_is_an_error(tmp_path):
    with pytest.raises(GymlabError, match="no results folder"):
        plot_folders([], tmp_path)


def test_a_comparison_of_algorithms_adds_the_panel_against_env_steps(make_folder, tmp_path):
    from gymlab.plots.curves import curves_figure

    dirs = [make_folder(tmp_path / algo, algo, "CartPole-v1", runs=2, episodes=30, speed=speed)
            for algo, speed in (("dqn", 1.0), ("ppo", 2.0))]
    exps = load_all(dirs)
    stem, title, series = figure_plan(exps)[-1]
    assert stem == "compare_CartPole-v1" and title == "DQN vs PPO on CartPole-v1"
    fig = curves_figure(series)
    by_steps = fig.axes[2]
    assert len(fig.axes) == 3 and by_steps.get_xlabel().startswith("cumulative time steps")
    for line, exp in zip(by_steps.get_lines(), exps):  # x: each episode's mean cum_steps, y: its mean length
        means = exp.records.groupby("episode")[["cum_steps", "length"]].mean()
        assert list(line.get_xdata()) == list(means["cum_steps"]) and list(line.get_ydata()) == list(means["length"])
    assert len(curves_figure(series[:1]).axes) == 2  # one algorithm: the study's two panels


def test_a_figure_that_would_be_empty_is_left_out_with_one_line(make_folder, constant, tmp_path, capsys):
    from gymlab.cli import main

    good = make_folder(tmp_path / "good", "reinforce", "CartPole-v0", records=constant([150, 190], 30))
    gone = make_folder(tmp_path / "gone", "dqn", "CartPole-v0", records=constant([150, 190], 30).assign(finite=False))
    with pytest.raises(SystemExit) as done:
        main(["plot", str(good), str(gone), "--out", str(tmp_path / "out")])
    out, err = capsys.readouterr()
    assert done.value.code == 0 and err == "DQN on CartPole-v0 (gone): no figure, no run stayed finite\n"
    written = sorted(p.name for p in (tmp_path / "out").iterdir())
    assert written == sorted(line.rsplit("/", 1)[-1] for line in out.split())
    assert {p.rsplit(".", 1)[0] for p in written} == {  # the comparison still shows the good one
        "curves_reinforce_CartPole-v0_good", "compare_CartPole-v0"}
    assert plot_folders([gone], tmp_path / "none") == [] and not (tmp_path / "none").exists()


def test_the_report_says_which_figures_it_left_out(make_folder, constant, tmp_path):
    from gymlab.report.build import write_report

    good = make_folder(tmp_path / "good", "reinforce", "Acrobot-v1", records=constant([150, 190], 130))
    gone = make_folder(tmp_path / "gone", "dqn", "CartPole-v0", records=constant([150, 190], 30).assign(finite=False))
    md, _ = write_report([good, gone], tmp_path / "report", budget=True)
    lines = md.read_text().splitlines()
    assert "DQN on CartPole-v0 (gone): no figure, no run stayed finite." in lines
    assert "DQN on CartPole-v0 (gone): no budget figure, no run stayed finite." in lines
    assert sorted(p.stem for p in (tmp_path / "report" / "figures").glob("*.png")) == [
        "budget_reinforce_Acrobot-v1", "curves_reinforce_Acrobot-v1_good"]
