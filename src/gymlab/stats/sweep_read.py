"""A sweep's per-cell scores and its confirmed best, from ranking.json or, without it, from sweep.parquet.

Computed here (as `gymlab.stats.core` defines them): over a cell's runs that stayed finite, the
IQM (mean of the middle 50%) and the mean of converged length, each with a bootstrap 95% CI (BCa, fixed
seed); the mean over finite runs of their mean length over all episodes; the fractions of all runs that
never solved and that went non-finite. Rank 1 is the best IQM in the environment's direction (longer for
CartPole, shorter for Acrobot); cells without a finite run rank last.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pandas as pd
import scipy.stats

from gymlab.errors import GymlabError
from gymlab.stats import core as stats
from gymlab.store.sweep_folder import RANKING_FILE, Sweep

RANKED_FIELDS = ("iqm", "iqm_ci", "mean", "mean_ci", "mean_all", "frac_unsolved", "frac_nonfinite", "rank")


def _cell_score(group: pd.DataFrame) -> dict[str, float]:
    """The numbers of one cell from its rows (one per run)."""
    finite = group.loc[group["finite"], "converged_mean"].to_numpy(dtype=float)
    mean = stats.mean_std_ci(finite)
    low, high = stats.bootstrap_ci(finite, statistic=stats.iqm)
    return {"runs": len(group), "runs_finite": finite.size,
            "iqm": float(stats.iqm(finite)) if finite.size else math.nan, "iqm_low": low, "iqm_high": high,
            "mean": mean["mean"], "mean_low": mean["ci_low"], "mean_high": mean["ci_high"],
            "mean_all": float(group.loc[group["finite"], "mean_all"].mean()) if finite.size else math.nan,
            "frac_unsolved": float(1 - group["solved"].mean()), "frac_nonfinite": float(1 - group["finite"].mean())}


def _ranked(table: pd.DataFrame, higher_is_better: bool) -> pd.DataFrame:
    """`table` with ranks by IQM (NaN last; ties by the mean, then order), sorted by rank."""
    sign = -1.0 if higher_is_better else 1.0
    order = sorted(range(len(table)), key=lambda i: (
        math.isnan(table["iqm"].iloc[i]), sign * np.nan_to_num(table["iqm"].iloc[i]),
        sign * np.nan_to_num(table["mean"].iloc[i]), i))
    table = table.iloc[order].copy()
    table["rank"] = np.arange(1, len(table) + 1)
    return table


def score_rows(rows: pd.DataFrame, higher_is_better: bool, cells: list[str] | None = None) -> pd.DataFrame:
    """Scores of each cell (index: cell name) from sweep rows of one phase, sorted by rank; `cells` lists
    the cells to include (those without rows get runs = 0 and NaN scores)."""
    names = cells if cells is not None else list(dict.fromkeys(rows["cell"]))
    groups = dict(tuple(rows.groupby("cell", sort=False)))
    empty = {"runs": 0, "runs_finite": 0, **{k: math.nan for k in ("iqm", "iqm_low", "iqm_high", "mean", "mean_low",
             "mean_high", "mean_all", "frac_unsolved", "frac_nonfinite")}}
    table = pd.DataFrame([_cell_score(groups[n]) if n in groups else empty for n in names], index=names)
    return _ranked(table, higher_is_better)


def _pair(value: Any) -> tuple[float, float]:
    """A CI written as [lo, hi] or {"low", "high"} (None: NaN)."""
    if isinstance(value, dict):
        value = (value.get("low", value.get("lo")), value.get("high", value.get("hi")))
    if isinstance(value, (list, tuple)) and len(value) == 2:
        return tuple(math.nan if v is None else float(v) for v in value)  # type: ignore[return-value]
    return math.nan, math.nan


def _ranking_cells(sweep: Sweep) -> dict[str, dict]:
    """ranking.json's per-cell entries by name: {"cells": [{"cell": name, ...}]} or {"cells": {name: {...}}}."""
    cells = sweep.ranking.get("cells", sweep.ranking)
    if isinstance(cells, list):
        cells = {str(c.get("cell", c.get("name"))): c for c in cells if isinstance(c, dict)}
    return {str(k): v for k, v in cells.items() if isinstance(v, dict) and "iqm" in v}


def _scores_from_ranking(sweep: Sweep, counts: pd.DataFrame) -> pd.DataFrame:
    """The table of `score_rows` with ranking.json's numbers (run counts from sweep.parquet)."""
    entries, file = _ranking_cells(sweep), sweep.path / RANKING_FILE
    rows = []
    for name in sweep.cells:
        entry = entries.get(name)
        if entry is None:
            raise GymlabError(f"{file}: no scores for cell {name!r}")
        missing = [f for f in RANKED_FIELDS if f not in entry]
        if missing:
            raise GymlabError(f"{file}: cell {name!r} lacks {', '.join(missing)}")
        num = {k: math.nan if entry[k] is None else float(entry[k]) for k in RANKED_FIELDS if not k.endswith("_ci")}
        (iqm_low, iqm_high), (mean_low, mean_high) = _pair(entry["iqm_ci"]), _pair(entry["mean_ci"])
        rows.append({"runs": counts.loc[name, "runs"], "runs_finite": counts.loc[name, "runs_finite"], **num,
                     "iqm_low": iqm_low, "iqm_high": iqm_high, "mean_low": mean_low, "mean_high": mean_high})
    table = pd.DataFrame(rows, index=list(sweep.cells))
    table["rank"] = table["rank"].astype(int)
    return table.sort_values("rank", kind="stable")


def sweep_scores(sweep: Sweep) -> pd.DataFrame:
    """Per-cell scores of the search phase, sorted by rank: ranking.json's if present, else computed."""
    rows = sweep.phase_rows("search")
    if sweep.ranking is None:
        return score_rows(rows, stats.higher_is_better(sweep.env_spec), list(sweep.cells))
    g = rows.groupby("cell")
    counts = pd.DataFrame({"runs": g.size(), "runs_finite": g["finite"].sum()}).reindex(list(sweep.cells)).fillna(0)
    return _scores_from_ranking(sweep, counts.astype(int))


def _prob_better(x: np.ndarray, y: np.ndarray, axis: int = -1) -> np.ndarray:
    """P(X > Y) + P(X = Y)/2 over all pairs along `axis`, batched over the other axes: the statistic of
    `stats.probability_of_improvement` (higher is better), vectorised for the bootstrap."""
    x, y = np.moveaxis(x, axis, -1)[..., :, None], np.moveaxis(y, axis, -1)[..., None, :]
    return (x > y).mean(axis=(-2, -1)) + 0.5 * (x == y).mean(axis=(-2, -1))


def prob_improvement_ci(x: np.ndarray, y: np.ndarray, higher_is_better: bool) -> tuple[float, float]:
    """Percentile bootstrap 95% CI of P(X better than Y), resampling paired runs (same run keys)."""
    if len(x) < 2 or np.ptp(np.concatenate([x, y])) == 0:
        return math.nan, math.nan
    sign = 1.0 if higher_is_better else -1.0
    res = scipy.stats.bootstrap(
        (sign * np.asarray(x, float), sign * np.asarray(y, float)), _prob_better, paired=True, vectorized=True,
        method="percentile", n_resamples=stats.BOOTSTRAP_RESAMPLES, batch=1000, confidence_level=stats.CONFIDENCE,
        rng=np.random.default_rng(stats.BOOTSTRAP_SEED))
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def _computed_confirmation(sweep: Sweep, best: str | None = None, runner: str | None = None) -> dict | None:
    """The confirm phase scored from sweep.parquet (best and runner-up: the top two, unless named);
    None if it has no rows."""
    rows = sweep.phase_rows("confirm")
    if rows.empty:
        return None
    hib = stats.higher_is_better(sweep.env_spec)
    table = score_rows(rows, hib)
    best = best or table.index[0]
    if best not in table.index:  # named by ranking.json but absent from sweep.parquet's confirm rows
        return {"best": best, "iqm": math.nan, "iqm_ci": (math.nan, math.nan), "runs": 0, "runner_up": runner,
                "prob_improvement": None, "prob_ci": None, "source": "sweep.parquet"}
    runner = runner or next((c for c in table.index if c != best), None)
    out = {"best": best, "iqm": table.loc[best, "iqm"], "iqm_ci": (table.loc[best, "iqm_low"], table.loc[best, "iqm_high"]),
           "runs": int(table.loc[best, "runs_finite"]), "runner_up": runner, "prob_improvement": None,
           "prob_ci": None, "source": "sweep.parquet"}
    if runner in table.index:
        finite = rows[rows["finite"]].pivot(index="run", columns="cell", values="converged_mean")[[best, runner]].dropna()
        x, y = finite[best].to_numpy(float), finite[runner].to_numpy(float)
        out.update(prob_improvement=stats.probability_of_improvement(x, y, hib),
                   prob_ci=prob_improvement_ci(x, y, hib), paired_runs=len(finite))
    return out


def _name(value: Any) -> str | None:
    """A cell named by a string or by a {"cell"/"name": ...} entry."""
    if isinstance(value, dict):
        value = value.get("cell", value.get("name"))
    return None if value is None else str(value)


def confirmation(sweep: Sweep) -> dict | None:
    """The confirmed best: {best, iqm, iqm_ci, runs, runner_up, prob_improvement, prob_ci, source};
    ranking.json's numbers where it records them, the rest computed from the confirm rows; None if no
    confirm phase ran."""
    ranking = sweep.ranking or {}
    best = _name(ranking.get("confirmed_best"))
    out = _computed_confirmation(sweep, best, _name(ranking.get("runner_up")))
    if best is None:
        return out
    out = out or {"best": best, "iqm": math.nan, "iqm_ci": (math.nan, math.nan), "runner_up": _name(
        ranking.get("runner_up")), "prob_improvement": None, "prob_ci": None}
    entry = ranking["confirmed_best"] if isinstance(ranking["confirmed_best"], dict) else {}
    out["source"] = RANKING_FILE
    if "iqm" in entry:
        out["iqm"] = float(entry["iqm"])
    given_ci = entry.get("iqm_ci", entry.get("ci", ranking.get("confirmed_best_ci")))
    if given_ci is not None:
        out["iqm_ci"] = _pair(given_ci)
    prob = ranking.get("prob_improvement")
    value = prob.get("value", prob.get("p")) if isinstance(prob, dict) else prob
    if value is not None:
        out["prob_improvement"] = float(value)
        out["prob_ci"] = _pair(prob.get("ci") if isinstance(prob, dict) else ranking.get("prob_improvement_ci"))
    return out


@dataclasses.dataclass(frozen=True)
class Scored:
    """A sweep's search scores (sorted by rank), its confirm phase (None if none ran) and its choice."""

    scores: pd.DataFrame
    confirmed: dict | None

    @property
    def chosen(self) -> str:
        """The confirmed best if a confirm phase ran, else the best-ranked search cell."""
        return self.confirmed["best"] if self.confirmed else str(self.scores.index[0])

    @property
    def how_chosen(self) -> str:
        return "confirmed best" if self.confirmed else "best IQM"


def score_sweep(sweep: Sweep) -> Scored:
    """`sweep_scores` and `confirmation` of a sweep; GymlabError if the confirmed best is no cell."""
    scored = Scored(sweep_scores(sweep), confirmation(sweep))
    if scored.chosen not in scored.scores.index:
        raise GymlabError(f"{sweep.path / RANKING_FILE}: confirmed best {scored.chosen!r} is not a cell of the sweep")
    return scored
