"""Statistics of saved results: converged lengths, episodes to solve, and comparisons between experiments.

Pure functions of a records DataFrame (the columns of `gymlab.record_schema.COLUMNS`, one row per (run,
episode)) and an `EnvSpec`. The bootstrap is `stats.bootstrap`'s (re-exported here). Definitions used
throughout:

- A run is *non-finite* if any of its episodes has ``finite == False``. Non-finite runs are removed
  before any mean, CI, curve or test and reported separately (`split_finite`); they are never averaged.
- *Converged length* of a run: mean length of its last `window` (100) episodes, or of all of them when
  the run has fewer.
- *Episodes to solve* of a run: the number of episodes played, counted from 1, up to and including the
  LAST episode of the first `window`-episode trailing window whose mean meets the spec's criterion
  (>= for CartPole, <= for Acrobot). A full window is required, so the smallest possible value is
  `window`. A run that never meets it is unsolved: NaN here, and +inf (worse than any solved run, tied
  with other unsolved runs) in quantiles and rank tests.
- Standard deviations over runs are sample standard deviations (ddof=1).
"""

from __future__ import annotations

import math
from typing import Any, Protocol

import numpy as np
import pandas as pd

from gymlab.envs.specs import EnvSpec, get_spec
from gymlab.stats.bootstrap import (  # noqa: F401  (the one bootstrap, numpy only)
    BOOTSTRAP_RESAMPLES,
    BOOTSTRAP_SEED,
    CONFIDENCE,
    bootstrap_ci,
)
from gymlab.stats.summary import (  # noqa: F401  (numpy-only parts, shared with the runner's summary)
    WINDOW,
    assemble,
    mean_std_ci,
    quantile_inf,
    solve_summary,
    trailing_means,
)
from gymlab.stats.summary import first_solved as first_solved_episode
from gymlab.store.files import json_safe


def _scipy_stats() -> Any:
    """scipy.stats, imported on first use: about a second, which a `gymlab train` does not pay."""
    import scipy.stats

    return scipy.stats


class ResultsLike(Protocol):
    """What `summarize` needs: `gymlab.store.results.Results` or anything shaped like it."""

    config: dict
    metadata: dict
    records: pd.DataFrame


def sorted_records(records: pd.DataFrame) -> pd.DataFrame:
    """Records ordered by run, then episode."""
    return records.sort_values(["run", "episode"], kind="stable")


def nonfinite_runs(records: pd.DataFrame) -> list[int]:
    """Runs with finite == False in any episode, ascending."""
    bad = records.loc[~records["finite"].astype(bool), "run"].unique()
    return sorted(int(r) for r in bad)


def split_finite(records: pd.DataFrame) -> tuple[pd.DataFrame, list[int]]:
    """(records of the runs that stayed finite throughout, ids of the runs excluded)."""
    excluded = nonfinite_runs(records)
    return records[~records["run"].isin(excluded)], excluded


def converged_lengths(records: pd.DataFrame, window: int = WINDOW) -> pd.Series:
    """Mean length of the last `window` episodes of each run (all of them if fewer), indexed by run."""
    tails = sorted_records(records).groupby("run", sort=True)["length"].apply(lambda s: s.tail(window).mean())
    return tails.astype(float).rename("converged_length")


def converged_at_budgets(records: pd.DataFrame, budgets: np.ndarray, window: int = WINDOW) -> np.ndarray:
    """[runs, budgets] converged length had each run stopped after B episodes: the mean length of the
    `window` episodes ending at episode B (of all B if B < window). Runs ascending; every B <= episodes."""
    table = records.pivot(index="run", columns="episode", values="length").sort_index()
    lengths = table.to_numpy(dtype=float)
    budgets = np.asarray(budgets, dtype=int)
    if budgets.size and (budgets.min() < 1 or budgets.max() > lengths.shape[1]):
        raise ValueError(f"budgets must lie in 1..{lengths.shape[1]}, got {budgets.min()}..{budgets.max()}")
    csum = np.concatenate([np.zeros((lengths.shape[0], 1)), np.cumsum(lengths, axis=1)], axis=1)
    start = np.maximum(budgets - window, 0)
    return (csum[:, budgets] - csum[:, start]) / (budgets - start)


def episodes_to_solve(records: pd.DataFrame, spec: EnvSpec, window: int = WINDOW) -> pd.Series:
    """`first_solved_episode` of each run (NaN: never solved), indexed by run; on the spec's metric
    column (the length for gymlab's envs, the return for a Gymnasium env with a reward threshold)."""
    per_run = sorted_records(records).groupby("run", sort=True)[spec.metric]
    return per_run.apply(lambda s: first_solved_episode(s.to_numpy(), spec, window)).astype(float).rename(
        "episodes_to_solve"
    )


def iqm(values: np.ndarray, axis: int | None = None) -> float | np.ndarray:
    """Interquartile mean: the mean of the middle 50% (25% trimmed from each end), as rliable defines it."""
    return _scipy_stats().trim_mean(np.asarray(values, dtype=float), 0.25, axis=axis)


def probability_of_improvement(x: np.ndarray, y: np.ndarray, higher_is_better: bool = True) -> float:
    """P(X better than Y) + P(X = Y)/2 over all pairs: Mann-Whitney U of x over (n*m), as in rliable."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if x.size == 0 or y.size == 0:
        return math.nan
    if not higher_is_better:
        x, y = -x, -y
    u = _scipy_stats().mannwhitneyu(x, y, alternative="two-sided").statistic
    return float(u / (x.size * y.size))


def compare_episodes_to_solve(a: np.ndarray, b: np.ndarray) -> dict[str, float]:
    """Mann-Whitney U test that `a` needs fewer episodes to solve than `b` (unsolved NaN -> +inf, last)."""
    a = np.where(np.isnan(np.asarray(a, dtype=float)), math.inf, a)
    b = np.where(np.isnan(np.asarray(b, dtype=float)), math.inf, b)
    if a.size == 0 or b.size == 0:
        return {"u": math.nan, "p_less": math.nan, "p_two_sided": math.nan, "prob_fewer": math.nan}
    if np.all(np.concatenate([a, b]) == a[0]):  # all tied (e.g. nobody solved): no evidence either way
        return {"u": a.size * b.size / 2, "p_less": 1.0, "p_two_sided": 1.0, "prob_fewer": 0.5}
    less = _scipy_stats().mannwhitneyu(a, b, alternative="less")
    two = _scipy_stats().mannwhitneyu(a, b, alternative="two-sided")
    return {
        "u": float(less.statistic),
        "p_less": float(less.pvalue),
        "p_two_sided": float(two.pvalue),
        "prob_fewer": probability_of_improvement(a, b, higher_is_better=False),
    }


def per_episode_length(records: pd.DataFrame, band: str = "std", confidence: float = CONFIDENCE) -> pd.DataFrame:
    """Mean length over runs at each episode with a band: "std" (±1 sd), "se" (±1 s.e.) or "ci"
    (Student-t CI of the mean). Columns: episode, mean, lower, upper, n."""
    if band not in ("std", "se", "ci"):
        raise ValueError(f"band must be 'std', 'se' or 'ci', not {band!r}")
    g = records.groupby("episode", sort=True)["length"]
    out = pd.DataFrame({"mean": g.mean(), "sd": g.std(ddof=1), "n": g.count()})
    half = out["sd"]
    if band in ("se", "ci"):
        half = out["sd"] / np.sqrt(out["n"])
    if band == "ci":
        half = half * _scipy_stats().t.ppf(0.5 + confidence / 2, np.maximum(out["n"] - 1, 1))
    out["lower"], out["upper"] = out["mean"] - half, out["mean"] + half
    return out.reset_index()[["episode", "mean", "lower", "upper", "n"]]


def mean_cum_steps(records: pd.DataFrame) -> pd.DataFrame:
    """Mean over runs of the cumulative environment steps at each episode. Columns: episode, cum_steps."""
    g = records.groupby("episode", sort=True)["cum_steps"].mean()
    return g.reset_index()


def higher_is_better(spec: EnvSpec) -> bool:
    """Whether a longer converged episode is better on this environment."""
    return spec.length_goal == "max"


def run_table(records: pd.DataFrame, spec: EnvSpec, window: int = WINDOW) -> pd.DataFrame:
    """One row per run (finite or not): episodes, finite, converged_length, episodes_to_solve."""
    g = records.groupby("run", sort=True)
    return pd.DataFrame({
        "episodes": g["episode"].count(),
        "finite": g["finite"].apply(lambda s: bool(s.astype(bool).all())),
        "converged_length": converged_lengths(records, window),
        "episodes_to_solve": episodes_to_solve(records, spec, window),
    })


def summarize(results: ResultsLike, window: int = WINDOW, confidence: float = CONFIDENCE) -> dict:
    """Headline numbers of one experiment, JSON-serialisable (NaN/inf as null); the runner computes the
    same from its arrays without pandas (`summary.summarize_records`)."""
    spec = get_spec(results.config["env"])
    records = results.records
    finite, excluded = split_finite(records)
    table = run_table(finite, spec, window)
    return assemble(results.config, spec, window, runs=records["run"].nunique(), excluded=excluded,
                    episodes=records["episode"].nunique(), run_ids=table.index.to_numpy(),
                    converged=mean_std_ci(table["converged_length"].to_numpy(), confidence),
                    converged_lengths=table["converged_length"].to_numpy(),
                    ets=table["episodes_to_solve"].to_numpy())


def compare(a: ResultsLike, b: ResultsLike, window: int = WINDOW) -> dict:
    """Two experiments on one env: P(a's converged length better than b's) and the episodes-to-solve
    test that a solves in fewer episodes than b. Finite runs only. JSON-serialisable.

    Episodes to solve are compared within the common budget (`horizon`: the fewest episodes any run of
    either experiment has): a run that solves only after it counts as unsolved, so a longer budget
    cannot make an algorithm look slower or faster than it is. An experiment without a finite run
    has a horizon of 0 and every statistic NaN (JSON null): there is nothing to compare."""
    env_a, env_b = a.config["env"], b.config["env"]
    if env_a != env_b:
        raise ValueError(f"cannot compare experiments on different environments: {env_a} vs {env_b}")
    spec = get_spec(env_a)
    ra, rb = split_finite(a.records)[0], split_finite(b.records)[0]
    ta, tb = run_table(ra, spec, window), run_table(rb, spec, window)
    sizes = [r.groupby("run").size() for r in (ra, rb)]
    horizon = int(min(s.min() for s in sizes)) if all(len(s) for s in sizes) else 0  # no finite run: no budget

    def censor(ets: pd.Series) -> np.ndarray:
        values = ets.to_numpy(dtype=float)
        return np.where(values > horizon, math.nan, values)

    return json_safe({
        "env": env_a,
        "prob_improvement_converged": probability_of_improvement(
            ta["converged_length"].to_numpy(), tb["converged_length"].to_numpy(), higher_is_better(spec)
        ),
        "horizon": horizon,
        "episodes_to_solve": compare_episodes_to_solve(
            censor(ta["episodes_to_solve"]), censor(tb["episodes_to_solve"])
        ),
    })
