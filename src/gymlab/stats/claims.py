"""Tests of the study's stated reasons for its step sizes (section 4.1, 4.2) on the runs of a search.

Per run (`run_measures`): unstable (never solved, or went non-finite), fluctuation (std of the episode
length over the last `WINDOW` episodes: how much a run still swings once it should have converged),
mean_all (mean length over all episodes: the cost of slow learning) and episodes_to_solve (+inf if never).

A claim "X is unstable relative to R" is tested on two measures, each one-sided that X is worse: the
fraction of unstable runs (Fisher's exact test; effect: the difference of the fractions) and the
fluctuation (Mann-Whitney U; effect: P(X fluctuates more than R), ties half). "X is too slow relative to
R" is tested on mean_all in the environment's worse direction and on episodes to solve (Mann-Whitney U;
effect: P(X worse than R)). A claim is supported when either of its two p-values is below ALPHA / 2
(Bonferroni over its two measures). The runs of a search are paired (same run keys); the unpaired tests
are the conservative choice.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pandas as pd
import scipy.stats

from gymlab.envs.specs import EnvSpec
from gymlab.stats import core as stats

ALPHA = 0.05


@dataclasses.dataclass(frozen=True)
class Claim:
    """One reason the study gives: on `env`, `value` is `kind` ("unstable" or "slow") next to `reference`."""

    algo: str
    env: str
    section: str
    quote: str
    kind: str
    value: float
    reference: float


CLAIMS: tuple[Claim, ...] = (
    Claim("reinforce", "Acrobot-v1", "4.2", "1e-3 \"returned results with fluctuations and instabilities\"",
          "unstable", 1e-3, 8e-4),
    Claim("reinforce", "Acrobot-v1", "4.2", "5e-4: \"the learning seemed to be too slow\"", "slow", 5e-4, 8e-4),
    Claim("reinforce", "CartPole-v0", "4.1", "\"We tried a higher rate, but it returned results with instabilities\"",
          "unstable", 2e-3, 1e-3),
    Claim("reinforce", "CartPole-v0", "4.1", "\"We tried a higher rate, but it returned results with instabilities\"",
          "unstable", 5e-3, 1e-3),
)


def run_measures(records: pd.DataFrame, spec: EnvSpec, window: int = stats.WINDOW) -> pd.DataFrame:
    """One row per run (index: run) with unstable, fluctuation, mean_all, episodes_to_solve."""
    runs = stats.sorted_records(records).groupby("run", sort=True)
    ets = stats.episodes_to_solve(records, spec, window)
    finite = runs["finite"].apply(lambda s: bool(s.astype(bool).all()))
    return pd.DataFrame({
        "unstable": ets.isna() | ~finite,
        "fluctuation": runs["length"].apply(lambda s: float(np.std(s.tail(window).to_numpy(float)))),
        "mean_all": runs["length"].mean().astype(float),
        "episodes_to_solve": ets.fillna(math.inf),
    })


def worse_mwu(x: np.ndarray, r: np.ndarray) -> dict[str, float]:
    """One-sided Mann-Whitney U that `x` is larger (worse) than `r`: {u, p, effect: P(x > r) + ties/2}."""
    x, r = np.asarray(x, dtype=float), np.asarray(r, dtype=float)
    if x.size == 0 or r.size == 0:
        return {"u": math.nan, "p": math.nan, "effect": math.nan}
    if np.all(np.concatenate([x, r]) == x[0]):  # all tied: no evidence either way
        return {"u": x.size * r.size / 2, "p": 1.0, "effect": 0.5}
    res = scipy.stats.mannwhitneyu(x, r, alternative="greater")
    return {"u": float(res.statistic), "p": float(res.pvalue), "effect": float(res.statistic / (x.size * r.size))}


def worse_fraction(x: np.ndarray, r: np.ndarray) -> dict[str, float]:
    """One-sided Fisher exact test that the fraction of True in `x` exceeds that in `r`:
    {frac, frac_ref, p, effect: frac - frac_ref}."""
    x, r = np.asarray(x, dtype=bool), np.asarray(r, dtype=bool)
    table = [[int(x.sum()), int((~x).sum())], [int(r.sum()), int((~r).sum())]]
    p = float(scipy.stats.fisher_exact(table, alternative="greater").pvalue)
    return {"frac": float(x.mean()), "frac_ref": float(r.mean()), "p": p, "effect": float(x.mean() - r.mean())}


def check_claim(kind: str, worse: pd.DataFrame, reference: pd.DataFrame, higher_is_better: bool) -> dict:
    """The two tests of a claim of `kind` on the `run_measures` of the claimed-worse cell and the reference;
    {"tests": {measure: result}, "verdict": "supported" | "not supported"}."""
    if kind == "unstable":
        tests = {"unstable": worse_fraction(worse["unstable"], reference["unstable"]),
                 "fluctuation": worse_mwu(worse["fluctuation"], reference["fluctuation"])}
    elif kind == "slow":
        sign = -1.0 if higher_is_better else 1.0  # worse = shorter on CartPole, longer on Acrobot
        tests = {"mean_all": worse_mwu(sign * worse["mean_all"].to_numpy(), sign * reference["mean_all"].to_numpy()),
                 "episodes_to_solve": worse_mwu(worse["episodes_to_solve"], reference["episodes_to_solve"])}
    else:
        raise ValueError(f"unknown claim kind {kind!r}; use 'unstable' or 'slow'")
    ps = [t["p"] for t in tests.values() if not math.isnan(t["p"])]
    supported = bool(ps) and min(ps) < ALPHA / len(tests)
    return {"tests": tests, "verdict": "supported" if supported else "not supported"}
