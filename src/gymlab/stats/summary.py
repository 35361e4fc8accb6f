"""summary.json of a finished experiment, from the records arrays with numpy alone (no pandas, no scipy).

The runner writes it at the end of every `gymlab train`, so it must not import pandas or scipy (over a
second of a small experiment's start-up). The numbers are `stats.summarize`'s, which reads the same
records as a DataFrame: the definitions are in `stats`' docstring, and the bootstrap CI of the mean is
`stats.bootstrap.bootstrap_ci`'s BCa interval (9999 resamples, fixed seed) with the normal cdf and its
inverse from the standard library (tests/experiments/test_summary.py holds both to the pandas/scipy
implementation on real results).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from gymlab.envs.specs import EnvSpec, get_spec
from gymlab.stats.bootstrap import BOOTSTRAP_SEED, CONFIDENCE, bootstrap_ci

WINDOW = 100


def summarize_records(exp_config: dict, records: dict[str, np.ndarray], window: int = WINDOW,
                      confidence: float = CONFIDENCE) -> dict:
    """`stats.summarize` of the `[runs, episodes]` record arrays of one experiment (runs 0.., in order)."""
    spec = get_spec(exp_config["env"])
    finite_runs = np.asarray(records["finite"]).astype(bool).all(axis=1)
    kept = np.flatnonzero(finite_runs)
    lengths = np.asarray(records["length"])[kept].astype(float)
    metric = np.asarray(records[spec.metric])[kept].astype(float)
    converged = lengths[:, -window:].mean(axis=1) if lengths.size else np.empty(0)
    ets = np.array([first_solved(m, spec, window) for m in metric], dtype=float)
    return assemble(exp_config, spec, window, runs=len(finite_runs), excluded=np.flatnonzero(~finite_runs),
                    episodes=lengths.shape[1] if lengths.ndim == 2 else 0, run_ids=kept,
                    converged=mean_std_ci(converged, confidence), converged_lengths=converged, ets=ets)


def assemble(exp_config: dict, spec: EnvSpec, window: int, *, runs: int, excluded: Any, episodes: int,
             run_ids: Any, converged: dict, converged_lengths: Any, ets: Any) -> dict:
    """The summary dict from its computed parts (shared with `stats.summarize`), JSON-safe."""
    from gymlab.store.files import json_safe

    return json_safe({
        "algo": exp_config.get("algo"),
        "env": exp_config["env"],
        "window": window,
        "runs": int(runs),
        "runs_finite": int(len(run_ids)),
        "runs_nonfinite": [int(r) for r in excluded],
        "episodes": int(episodes),
        "solved_length": spec.solved_length,
        "length_goal": spec.length_goal,
        "converged": converged,
        "converged_mean_solved": bool(spec.is_solved(converged["mean"])) if converged["n"] else False,
        "solve": solve_summary(ets),
        "per_run": {
            "run": [int(r) for r in run_ids],
            "converged_length": [float(v) for v in converged_lengths],
            "episodes_to_solve": [float(v) for v in ets],
        },
    })


def write_summary(out: Path, exp_config: dict, records: dict[str, np.ndarray], wall_time_s: float) -> None:
    """OUT/summary.json of the records, with the experiment's wall time."""
    from gymlab.store import files as _io

    summary = summarize_records(exp_config, records)
    summary["wall_time_s"] = wall_time_s
    _io.write_json(Path(out) / "summary.json", summary)


def trailing_means(lengths: np.ndarray, window: int = WINDOW) -> np.ndarray:
    """Means of each full `window` of `lengths`; element i covers episodes i .. i+window-1 (0-based)."""
    lengths = np.asarray(lengths, dtype=float)
    if len(lengths) < window:
        return np.empty(0)
    csum = np.concatenate([[0.0], np.cumsum(lengths)])
    return (csum[window:] - csum[:-window]) / window


def first_solved(lengths: np.ndarray, spec: EnvSpec, window: int = WINDOW) -> float:
    """Episodes played (1-based, window's last episode included) when the trailing mean first meets
    the criterion; NaN if it never does."""
    means = trailing_means(lengths, window)
    hits = np.flatnonzero(means >= spec.solved_length if spec.length_goal == "max" else means <= spec.solved_length)
    return float(hits[0] + window) if hits.size else math.nan


def quantile_inf(values: np.ndarray, q: float) -> float:
    """Linear-interpolated quantile (numpy's default) that allows +inf values without producing NaN."""
    v = np.sort(np.asarray(values, dtype=float))
    if v.size == 0:
        return math.nan
    h = (v.size - 1) * q
    lo, hi = math.floor(h), math.ceil(h)
    if lo == hi or v[lo] == v[hi]:
        return float(v[lo])
    if math.isinf(v[hi]):
        return math.inf
    return float(v[lo] + (h - lo) * (v[hi] - v[lo]))


def solve_summary(ets: Any) -> dict[str, float]:
    """Median and quartiles of episodes to solve (unsolved = +inf), and how many runs solved."""
    values = np.asarray(ets, dtype=float)
    ranked = np.where(np.isnan(values), math.inf, values)
    solved = values[~np.isnan(values)]
    q25, median, q75 = (quantile_inf(ranked, q) for q in (0.25, 0.5, 0.75))
    return {
        "n_runs": int(values.size),
        "n_solved": int(solved.size),
        "fraction_solved": float(solved.size / values.size) if values.size else math.nan,
        "median": median,
        "q25": q25,
        "q75": q75,
        "iqr": q75 - q25 if not (math.isinf(q75) and math.isinf(q25)) else math.nan,
        "median_solved_only": float(np.median(solved)) if solved.size else math.nan,
    }


def mean_std_ci(values: np.ndarray, confidence: float = CONFIDENCE, seed: int = BOOTSTRAP_SEED) -> dict[str, float]:
    """Mean, sample std and bootstrap CI (`bootstrap_ci` of the mean, the standard library's normal) of
    `values`."""
    values = np.asarray(values, dtype=float)
    low, high = bootstrap_ci(values, confidence, seed=seed, normal="stdlib")
    return {
        "n": int(values.size),
        "mean": float(values.mean()) if values.size else math.nan,
        "std": float(values.std(ddof=1)) if values.size > 1 else math.nan,
        "ci_low": low,
        "ci_high": high,
        "confidence": confidence,
    }
