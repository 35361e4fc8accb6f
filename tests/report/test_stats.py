"""stats.core against hand-computed values on small arrays."""

from __future__ import annotations

import json
import math
import types

import numpy as np
import pandas as pd
import pytest

from gymlab.envs.specs import EnvSpec, get_spec
from gymlab.stats import core as stats

CARTPOLE, ACROBOT = get_spec("CartPole-v0"), get_spec("Acrobot-v1")


def frame(lengths_by_run: dict[int, list[float]], nonfinite: dict[int, int] | None = None) -> pd.DataFrame:
    """Records with the given lengths; nonfinite maps run -> the episode whose finite flag is False."""
    rows = []
    for run, lengths in lengths_by_run.items():
        for ep, n in enumerate(lengths):
            rows.append({"run": run, "episode": ep, "length": n, "return": float(n), "cum_steps": 0,
                         "loss": 0.0, "value_mean": 0.0, "finite": (nonfinite or {}).get(run) != ep})
    return pd.DataFrame(rows)


def results(records: pd.DataFrame, env: str = "CartPole-v0", algo: str = "dqn"):
    return types.SimpleNamespace(config={"env": env, "algo": algo}, metadata={}, records=records)


def test_converged_length_is_the_mean_of_the_last_window_or_all_episodes():
    df = frame({0: [1, 2, 3], 1: [4, 4, 10]})
    assert stats.converged_lengths(df, window=2).tolist() == [2.5, 7.0]
    assert stats.converged_lengths(df).tolist() == [2.0, 6.0]  # fewer than 100 episodes: all of them


def test_converged_length_follows_episode_order_not_row_order():
    df = frame({0: [1, 2, 3, 40]}).sample(frac=1.0, random_state=3)
    assert stats.converged_lengths(df, window=2).tolist() == [21.5]


def test_episodes_to_solve_counts_up_to_the_last_episode_of_the_first_solving_window():
    df = frame({0: [190, 195, 200, 200, 190], 1: [200, 200, 100, 200, 200, 200], 2: [100] * 5})
    ets = stats.episodes_to_solve(df, CARTPOLE, window=3)
    assert ets[0] == 3.0  # (190 + 195 + 200) / 3 = 195 >= 195: solved by the window's last episode, no. 3
    assert ets[1] == 6.0  # windows 166.7, 166.7, 166.7, then 200 over episodes 4-6
    assert math.isnan(ets[2])


def test_episodes_to_solve_on_acrobot_needs_short_episodes():
    assert stats.first_solved_episode(np.array([120, 100, 80, 90]), ACROBOT, window=2) == 3.0
    assert math.isnan(stats.first_solved_episode(np.array([120, 101, 120]), ACROBOT, window=2))


def test_a_window_must_be_full_to_count_as_solved():
    assert math.isnan(stats.first_solved_episode(np.full(99, 200.0), CARTPOLE))
    assert stats.first_solved_episode(np.full(100, 200.0), CARTPOLE) == 100.0


def test_solve_summary_ranks_unsolved_runs_last():
    s = stats.solve_summary(np.array([3.0, 6.0, np.nan, np.nan]))
    assert (s["n_runs"], s["n_solved"], s["fraction_solved"]) == (4, 2, 0.5)
    assert s["q25"] == pytest.approx(5.25) and math.isinf(s["median"]) and math.isinf(s["q75"])
    assert s["median_solved_only"] == 4.5
    s = stats.solve_summary(np.array([3.0, 6.0, 9.0, np.nan]))
    assert (s["q25"], s["median"]) == (5.25, 7.5) and math.isinf(s["q75"])
    s = stats.solve_summary(np.array([10.0, 20.0, 30.0, 40.0, 50.0]))
    assert (s["q25"], s["median"], s["q75"], s["iqr"]) == (20.0, 30.0, 40.0, 20.0)


def test_bootstrap_ci_contains_the_mean_and_is_deterministic():
    values = np.array([190.0, 195.0, 197.0, 199.0, 200.0, 185.0])
    low, high = stats.bootstrap_ci(values)
    assert low < values.mean() < high
    assert stats.bootstrap_ci(values) == (low, high)
    assert stats.bootstrap_ci(np.full(5, 7.0)) == (7.0, 7.0)
    assert all(math.isnan(v) for v in stats.bootstrap_ci(np.array([1.0])))


def test_probability_of_improvement_counts_pairs_with_half_ties():
    # pairs (3,1)=1, (3,3)=1/2, (4,1)=1, (4,3)=1 -> 3.5 / 4
    assert stats.probability_of_improvement([3, 4], [1, 3]) == 0.875
    assert stats.probability_of_improvement([3, 4], [1, 3], higher_is_better=False) == 0.125


def test_mann_whitney_on_episodes_to_solve_puts_unsolved_runs_last():
    t = stats.compare_episodes_to_solve(np.array([1.0, 2.0, 3.0]), np.array([4.0, 5.0, np.nan]))
    assert t["u"] == 0.0 and t["prob_fewer"] == 1.0
    assert t["p_less"] == pytest.approx(1 / 20)  # exact: the one ordering of C(6, 3) = 20 with U = 0
    t = stats.compare_episodes_to_solve(np.array([np.nan, np.nan]), np.array([500.0, 600.0]))
    assert t["prob_fewer"] == 0.0 and t["p_less"] > 0.5
    t = stats.compare_episodes_to_solve(np.array([np.nan, np.nan]), np.array([np.nan]))
    assert (t["p_less"], t["prob_fewer"]) == (1.0, 0.5)


def test_per_episode_bands():
    df = frame({0: [1, 10], 1: [3, 10]})
    std = stats.per_episode_length(df, "std").iloc[0]
    assert (std["mean"], std["n"]) == (2.0, 2) and std["upper"] - 2 == pytest.approx(math.sqrt(2))
    assert stats.per_episode_length(df, "se").iloc[0]["upper"] == pytest.approx(3.0)
    assert stats.per_episode_length(df, "ci").iloc[0]["upper"] == pytest.approx(2 + 12.7062, abs=1e-3)
    with pytest.raises(ValueError):
        stats.per_episode_length(df, "iqr")


def test_summarize_excludes_nonfinite_runs_and_reports_them():
    df = frame({0: [10] * 5, 1: [20] * 5, 2: [1000] * 5}, nonfinite={2: 4})
    s = stats.summarize(results(df))
    json.dumps(s, allow_nan=False)
    assert (s["runs"], s["runs_finite"], s["runs_nonfinite"]) == (3, 2, [2])
    c = s["converged"]
    assert c["mean"] == 15.0 and c["std"] == pytest.approx(math.sqrt(50))
    assert c["ci_low"] <= 15.0 <= c["ci_high"]
    assert s["solve"]["median"] is None and s["solve"]["n_solved"] == 0  # unsolved: null, not inf
    assert s["per_run"]["run"] == [0, 1]


def test_summarize_with_no_finite_run():
    s = stats.summarize(results(frame({0: [10] * 3}, nonfinite={0: 0})))
    assert s["runs_finite"] == 0 and s["converged"]["mean"] is None and s["runs_nonfinite"] == [0]


def test_compare_uses_the_direction_of_the_env():
    short, long = frame({0: [80] * 3, 1: [90] * 3}), frame({0: [150] * 3, 1: [160] * 3})
    assert stats.compare(results(short, "Acrobot-v1"), results(long, "Acrobot-v1"))["prob_improvement_converged"] == 1.0
    assert stats.compare(results(short), results(long))["prob_improvement_converged"] == 0.0
    with pytest.raises(ValueError, match="different environments"):
        stats.compare(results(short), results(long, "Acrobot-v1"))


def test_compare_with_an_experiment_without_a_finite_run_has_nothing_to_compare():
    diverged, fine = frame({0: [10] * 3, 1: [12] * 3}, nonfinite={0: 0, 1: 1}), frame({0: [150] * 3})
    for a, b in ((diverged, fine), (fine, diverged)):
        c = stats.compare(results(a), results(b))
        assert c["horizon"] == 0 and c["prob_improvement_converged"] is None
        assert c["episodes_to_solve"]["p_less"] is None and c["episodes_to_solve"]["prob_fewer"] is None


def test_episodes_to_solve_reads_the_specs_metric_column():
    # lengths never meet 150, returns reach 150 from episode 3 on: a return-metric spec solves at 4 (1-based)
    records = pd.DataFrame({"run": 0, "episode": range(6), "length": [10] * 6,
                            "return": [0.0, 0.0, 0.0, 150.0, 150.0, 150.0]})
    by_return = EnvSpec("gymnasium:X", 500, 150.0, 150.0, "max", metric="return")
    assert stats.episodes_to_solve(records, by_return, window=1).tolist() == [4.0]
    by_length = EnvSpec("gymnasium:X", 500, 150.0, 150.0, "max", metric="length")
    assert np.isnan(stats.episodes_to_solve(records, by_length, window=1).iloc[0])


def test_compare_censors_episodes_to_solve_at_the_common_budget():
    spec = get_spec("CartPole-v0")
    window = stats.WINDOW

    def folder(first_good: list[int], episodes: int) -> types.SimpleNamespace:
        rows = [{"run": r, "episode": e, "length": 200 if e >= g else 10, "return": 0.0, "cum_steps": 0,
                 "loss": 0.0, "value_mean": 0.0, "finite": True}
                for r, g in enumerate(first_good) for e in range(episodes)]
        return types.SimpleNamespace(config={"env": "CartPole-v0"}, records=pd.DataFrame(rows))

    fast = folder([0, 0, 0], episodes=150)  # solve at episode 100 (1-based), within a 150-episode budget
    # a window first means >= 195 with 98 of its 100 episodes at 200 steps: episodes 298, 348, 398 (1-based)
    slow = folder([200, 250, 300], episodes=500)
    c = stats.compare(fast, slow, window)
    assert c["horizon"] == 150
    # within the horizon every slow run is unsolved, so the fast experiment is better, not tied or worse
    assert c["episodes_to_solve"]["prob_fewer"] == 1.0
    assert c["episodes_to_solve"]["p_less"] < 0.1
    assert stats.episodes_to_solve(slow.records, spec, window).tolist() == [298.0, 348.0, 398.0]
