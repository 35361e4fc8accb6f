"""Budget sensitivity: converged length at each budget (checked by hand), the first budget reaching the
study's number, the figure's lines and marks, and the report section."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from gymlab.errors import GymlabError
from gymlab.plots.budget import budget_curve, budget_figure, budget_grid, budget_reached
from gymlab.report.budget import budget_section
from gymlab.report.render import Image, Para
from gymlab.stats import core as stats
from gymlab.store import results


def ramp(runs: int, episodes: int, offset: float = 0.0) -> pd.DataFrame:
    """Run r's episode e lasts e + 1 + r * offset steps: every window mean is known in closed form."""
    rows = [pd.DataFrame({"run": r, "episode": np.arange(episodes), "length": np.arange(1, episodes + 1) + r * offset,
                          "finite": True}) for r in range(runs)]
    return pd.concat(rows, ignore_index=True)


def test_converged_at_budgets_by_hand():
    at = stats.converged_at_budgets(ramp(3, 300, offset=10), [50, 100, 250, 300])
    # B >= 100: mean of lengths B-99 .. B = B - 49.5; B < 100: mean of 1 .. B = (B + 1) / 2; plus 10 r
    expected = np.array([25.5, 50.5, 200.5, 250.5])[None, :] + 10 * np.arange(3)[:, None]
    np.testing.assert_allclose(at, expected)
    with pytest.raises(ValueError, match="budgets"):
        stats.converged_at_budgets(ramp(1, 50), [51])


def test_the_last_budget_is_the_converged_length():
    records = ramp(4, 230, offset=3)
    np.testing.assert_allclose(stats.converged_at_budgets(records, [230])[:, 0], stats.converged_lengths(records))


def test_budget_grid_spans_one_window_to_the_end():
    grid = budget_grid(2000)
    assert grid[0] == 100 and grid[-1] == 2000 and np.all(np.diff(grid) > 0) and 35 <= len(grid) <= 40
    assert budget_grid(60)[0] == 60


def test_budget_reached(make_folder, constant, tmp_path):
    exp = results.load(make_folder(tmp_path / "c", "dqn", "CartPole-v0", records=constant([150, 190, 196, 199], 300)))
    curve = budget_curve(exp)
    assert np.allclose(curve["mean"], 183.75)  # constant lengths: the same at every budget
    assert budget_reached(curve, 183.0, True) == {"first_in_ci": 100, "first_mean_reaches": 100}
    assert budget_reached(curve, 199.0, True) == {"first_in_ci": None, "first_mean_reaches": None}


@pytest.fixture
def acrobot(make_folder, tmp_path):
    """REINFORCE on Acrobot-v1 with 300 and 600 episodes (the second keeps improving)."""
    return [results.load(make_folder(tmp_path / f"rf{n}", "reinforce", "Acrobot-v1", runs=5, episodes=n,
                                        speed=0.3, seed=n)) for n in (300, 600)]


def test_budget_figure_draws_one_band_per_folder_and_the_study_number(acrobot):
    fig = budget_figure([("300", acrobot[0]), ("600", acrobot[1])], study_mean=93.395, study_label="study (4.2)")
    ax = fig.axes[0]
    curves = [line for line in ax.get_lines() if line.get_label().startswith(("300", "600"))]
    assert [c.get_xdata()[-1] for c in curves] == [300, 600] and len(ax.collections) == 2
    np.testing.assert_allclose(curves[1].get_ydata(), budget_curve(acrobot[1])["mean"])
    assert any(line.get_ydata()[0] == 93.395 and line.get_linestyle() == "--" for line in ax.get_lines())
    reached = [budget_reached(budget_curve(e), 93.395, False)["first_in_ci"] for e in acrobot]
    marks = [line for line in ax.get_lines() if line.get_marker() == "v"]
    assert [m.get_xdata()[0] for m in marks] == [b for b in reached if b is not None]
    assert "study (4.2): 93.395" in [t.get_text() for t in ax.get_legend().get_texts()]


def test_budget_figure_refuses_two_experiments(folders):
    exps = [results.load(folders[("dqn", "CartPole-v0")]), results.load(folders[("reinforce", "CartPole-v0")])]
    with pytest.raises(GymlabError, match="one \\(algo, env\\)"):
        budget_figure([("a", exps[0]), ("b", exps[1])])


def test_budget_section_says_where_the_study_number_is_reached(acrobot, tmp_path):
    blocks, out = budget_section([e.path for e in acrobot], tmp_path)
    text = blocks[2].text
    assert text.startswith("REINFORCE on Acrobot-v1, study 93.395: rf300: ")
    for item in out:
        b = item["first_in_ci"]
        assert (f"inside the 95% CI first at B = {b}" if b else "never inside the 95% CI") in text
    assert (tmp_path / "budget_reinforce_Acrobot-v1.png").is_file()


def test_a_folder_with_no_budget_curve_is_left_out_with_the_reason(make_folder, constant, tmp_path):
    short = make_folder(tmp_path / "rf50", "reinforce", "CartPole-v0", records=constant([150, 190], 50))
    full = make_folder(tmp_path / "rf300", "reinforce", "CartPole-v0", records=constant([150, 190], 300))
    diverged = make_folder(tmp_path / "dqn", "dqn", "CartPole-v0",
                           records=constant([150, 190], 300).assign(finite=False))
    blocks, out = budget_section([short, full, diverged], tmp_path / "figures")
    lines = [b.text for b in blocks if isinstance(b, Para)]
    assert ("REINFORCE on CartPole-v0 (rf50): no budget figure, its runs have 50 episodes, no more than the "
            "100-episode window (a single budget).") in lines
    assert "DQN on CartPole-v0 (dqn): no budget figure, no run stayed finite." in lines
    assert [(o["folder"], o.get("left_out", "drawn")[:13]) for o in out] == [
        (str(short), "its runs have"), (str(full), "drawn"), (str(diverged), "no run stayed")]
    assert sorted(p.name for p in (tmp_path / "figures").iterdir()) == [
        "budget_reinforce_CartPole-v0.pdf", "budget_reinforce_CartPole-v0.png"]  # the DQN figure left out
    assert [b.caption for b in blocks if isinstance(b, Image)] == [
        "REINFORCE on CartPole-v0: converged length against the episode budget"]
    with pytest.raises(GymlabError, match="rf50: no budget figure: its runs have 50 episodes"):
        budget_figure([("rf50", results.load(short)), ("rf300", results.load(full))])


def test_iqm_and_its_ci():
    values = np.array([1.0, 2, 3, 4, 5, 6, 7, 100])
    assert stats.iqm(values) == pytest.approx(4.5)  # the middle half: 3, 4, 5, 6
    low, high = stats.bootstrap_ci(values, statistic=stats.iqm)
    assert low < 4.5 < high and (low, high) == stats.bootstrap_ci(values, statistic=stats.iqm)
    assert stats.bootstrap_ci(values) != (low, high)  # the mean's CI is another one
