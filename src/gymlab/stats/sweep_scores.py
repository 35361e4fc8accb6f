"""Scores of a sweep: one row per (cell, run), the ranking of the cells and the confirmation of the best.

Per run (from its cell's records): converged_mean (mean length of the last 100 episodes), mean_all
(mean length over all episodes: low for "too slow"), solved / episodes_to_solve, finite. A run that went
non-finite keeps its episode lengths in the scores (the broken network played them), so instability
costs a cell instead of being filtered out; frac_nonfinite says how often it happened.

Per cell: IQM (mean of the middle 50 %, rliable's definition: scipy trim_mean 0.25) and mean of
converged_mean with seeded bootstrap 95 % CIs (`stats.bootstrap_ci`), mean_all, frac_unsolved,
frac_nonfinite; cells ranked by IQM (then mean) in the env's better direction. The confirmation re-runs
the top cells on fresh keys and reports the confirmed best with its CI and the probability of
improvement (`stats.probability_of_improvement`) over the runner-up, with a paired bootstrap CI (the
confirmed cells share their run keys, so run i of each is resampled together).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd
import scipy.stats

from gymlab.envs.specs import get_spec
from gymlab.stats import core as stats

POI_RESAMPLES = 2000


def run_rows(records: pd.DataFrame, env_id: str, cell: str, phase: str, values: dict[str, Any]) -> pd.DataFrame:
    """The sweep.parquet rows of one cell: one per run (columns in docs/architecture.md)."""
    spec = get_spec(env_id)
    g = records.groupby("run", sort=True)
    ets = stats.episodes_to_solve(records, spec)
    frame = pd.DataFrame({
        "cell": cell, "phase": phase, "run": g["run"].first().astype(int).to_numpy(),
        **{k: [tuple_free(v)] * g.ngroups for k, v in values.items()},
        "converged_mean": stats.converged_lengths(records).to_numpy(),
        "mean_all": g["length"].mean().astype(float).to_numpy(),
        "solved": ets.notna().to_numpy(),
        "episodes_to_solve": ets.to_numpy(dtype=float),
        "finite": g["finite"].apply(lambda s: bool(s.astype(bool).all())).to_numpy(),
    })
    return frame


def tuple_free(v: Any) -> Any:
    """A Parquet-friendly cell value: lists (hidden widths) as "64x64"."""
    return "x".join(map(str, v)) if isinstance(v, (list, tuple)) else v


def iqm(values: np.ndarray, axis: int = -1) -> Any:
    """Interquartile mean: the mean of the middle 50 % (25 % cut from each end)."""
    return scipy.stats.trim_mean(values, 0.25, axis=axis)


def cell_scores(rows: pd.DataFrame, seed: int = stats.BOOTSTRAP_SEED) -> dict[str, Any]:
    """The scores of one cell's rows (see the module docstring)."""
    x = rows["converged_mean"].to_numpy(dtype=float)
    mean = stats.mean_std_ci(x, seed=seed)
    return {
        "runs": int(x.size),
        "iqm": float(iqm(x)) if x.size else math.nan,
        "iqm_ci": list(stats.bootstrap_ci(x, seed=seed, statistic=iqm)),
        "mean": mean["mean"],
        "mean_ci": [mean["ci_low"], mean["ci_high"]],
        "mean_all": float(rows["mean_all"].mean()),
        "frac_unsolved": float(1 - rows["solved"].mean()),
        "frac_nonfinite": float(1 - rows["finite"].mean()),
    }


def rank_cells(rows: pd.DataFrame, cells: list[dict[str, Any]], higher_is_better: bool) -> list[dict[str, Any]]:
    """Every cell of `cells` ({name, values}) with its scores and rank (1 = best), best first."""
    scored = []
    for cell in cells:
        mine = rows[rows["cell"] == cell["name"]]
        scored.append({"cell": cell["name"], "values": cell["values"], **cell_scores(mine)})
    sign = 1.0 if higher_is_better else -1.0
    scored.sort(key=lambda s: (-sign * _num(s["iqm"]), -sign * _num(s["mean"]), s["cell"]))
    for rank, s in enumerate(scored, start=1):
        s["rank"] = rank
    return scored


def _num(x: float) -> float:
    """NaN sorts last in either direction."""
    return -math.inf if math.isnan(x) else x


def confirmation(rows: pd.DataFrame, cells: list[dict[str, Any]], higher_is_better: bool,
                 seed: int = stats.BOOTSTRAP_SEED) -> dict[str, Any]:
    """The confirm phase: the confirmed cells ranked on their fresh runs, the best, and its probability
    of improvement over the runner-up with a paired bootstrap CI (None without a runner-up)."""
    ranked = rank_cells(rows, cells, higher_is_better)
    best = ranked[0]
    out: dict[str, Any] = {"cells": ranked, "confirmed_best": best["cell"], "confirmed_best_values": best["values"],
                           "iqm": best["iqm"], "iqm_ci": best["iqm_ci"], "mean": best["mean"],
                           "mean_ci": best["mean_ci"], "runner_up": None, "prob_improvement": None,
                           "prob_improvement_ci": None}
    if len(ranked) > 1:
        up = ranked[1]
        x = _by_run(rows, best["cell"])
        y = _by_run(rows, up["cell"])
        out.update(runner_up=up["cell"],
                   prob_improvement=stats.probability_of_improvement(x, y, higher_is_better),
                   prob_improvement_ci=paired_poi_ci(x, y, higher_is_better, seed))
    return out


def _by_run(rows: pd.DataFrame, cell: str) -> np.ndarray:
    return rows[rows["cell"] == cell].sort_values("run")["converged_mean"].to_numpy(dtype=float)


def paired_poi_ci(x: np.ndarray, y: np.ndarray, higher_is_better: bool, seed: int = stats.BOOTSTRAP_SEED,
                  n_resamples: int = POI_RESAMPLES) -> list[float]:
    """Percentile 95 % CI of P(X > Y) resampling run indices jointly (x[i], y[i] share run i's key)."""
    rng = np.random.default_rng(seed)
    n = min(x.size, y.size)
    draws = [stats.probability_of_improvement(x[idx], y[idx], higher_is_better)
             for idx in rng.integers(0, n, size=(n_resamples, n))]
    low, high = np.percentile(draws, [100 * (1 - stats.CONFIDENCE) / 2, 100 * (1 + stats.CONFIDENCE) / 2])
    return [float(low), float(high)]


def format_ranking(ranking: dict[str, Any]) -> str:
    """The ranking table (and the confirmation) as plain text."""
    lines = [f"{'rank':>4}  {'cell':<32} {'IQM':>8} {'95% CI':>19} {'mean':>8} {'mean all':>8} "
             f"{'unsolved':>8} {'nonfinite':>9}"]
    for s in ranking["cells"]:
        ci = "[{:.1f}, {:.1f}]".format(*[_num(v) for v in s["iqm_ci"]])
        lines.append(f"{s['rank']:>4}  {s['cell']:<32} {s['iqm']:>8.1f} {ci:>19} {s['mean']:>8.1f} "
                     f"{s['mean_all']:>8.1f} {s['frac_unsolved']:>8.0%} {s['frac_nonfinite']:>9.0%}")
    conf = ranking.get("confirm")
    if conf:
        lo, hi = conf["iqm_ci"]
        lines.append(f"confirmed best on fresh runs: {conf['confirmed_best']} IQM {conf['iqm']:.1f} "
                     f"[{_num(lo):.1f}, {_num(hi):.1f}]")
        if conf["runner_up"] is not None:
            plo, phi = conf["prob_improvement_ci"]
            lines.append(f"P(improvement over {conf['runner_up']}) = {conf['prob_improvement']:.2f} "
                         f"[{plo:.2f}, {phi:.2f}]")
    return "\n".join(lines)
