"""Scores of a sweep: one row per (cell, run), the ranking of the cells and the confirmation of the best.

Per run (from its cell's records): converged_mean (mean length of the last 100 episodes), mean_all
(mean length over all episodes: low for "too slow"), solved / episodes_to_solve, finite. A run that went
non-finite keeps its episode lengths in the scores (the broken network played them), so instability
costs a cell instead of being filtered out; frac_nonfinite says how often it happened.

Per cell: IQM (mean of the middle 50 %, rliable's definition: `stats.iqm`) and mean of converged_mean
with seeded BCa bootstrap 95 % CIs (`stats.bootstrap_ci`; the mean's with the standard library's normal,
as summary.json's, the IQM's with scipy's, as 0.2.1 computed them), mean_all, frac_unsolved,
frac_nonfinite; cells ranked by IQM (then mean; `--rank-by mean` the other way round) in the env's
better direction. The confirmation re-runs
the top cells on fresh keys and reports the confirmed best with its CI and the probability of
improvement (`stats.probability_of_improvement`) over the runner-up, with a paired bootstrap CI (the
confirmed cells share their run keys, so run i of each is resampled together).

The sweep (`sweeps.run.execute`) writes these into DIR/ranking.json: `search_ranking`'s dict (with
successive halving `halving_ranking`'s, which adds the plan and every rung's ranking and survivors), the
confirm phase (`confirm_phase`) nested under "confirm". The report and the figures read that file as written
(`read_ranking`); only where it is missing do they compute the same dict from sweep.parquet, with the
same functions.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pandas as pd

from gymlab.errors import GymlabError
from gymlab.stats import core as stats
from gymlab.stats.bootstrap import paired_percentile_ci
from gymlab.store.files import json_safe
from gymlab.store.sweep_folder import RANKING_FILE, Sweep

POI_RESAMPLES = 2000
RANK_BY = ("iqm", "mean")  # what ranks the cells (`gymlab sweep --rank-by`)


def run_rows(records: pd.DataFrame, env_id: str, cell: str, phase: str, values: dict[str, Any]) -> pd.DataFrame:
    """The sweep.parquet rows of one cell: one per run (columns in docs/architecture.md)."""
    spec = stats.get_spec(env_id)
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


def cell_scores(rows: pd.DataFrame, seed: int = stats.BOOTSTRAP_SEED, cis: bool = True) -> dict[str, Any]:
    """The scores of one cell's rows (see the module docstring); without `cis`, no bootstrap CIs (NaN):
    what ranking alone needs, in a fraction of the time."""
    x = rows["converged_mean"].to_numpy(dtype=float)

    def ci(statistic, normal: str) -> list[float]:
        return list(stats.bootstrap_ci(x, seed=seed, statistic=statistic, normal=normal)) if cis else [math.nan] * 2

    return {
        "runs": int(x.size),
        "iqm": float(stats.iqm(x)) if x.size else math.nan,
        "iqm_ci": ci(stats.iqm, "scipy"),
        "mean": float(x.mean()) if x.size else math.nan,
        "mean_ci": ci(np.mean, "stdlib"),  # mean_std_ci's interval
        "mean_all": float(rows["mean_all"].mean()),
        "frac_unsolved": float(1 - rows["solved"].mean()),
        "frac_nonfinite": float(1 - rows["finite"].mean()),
    }


def rank_cells(rows: pd.DataFrame, cells: list[dict[str, Any]], higher_is_better: bool,
               by: str = "iqm", cis: bool = True) -> list[dict[str, Any]]:
    """Every cell of `cells` ({name, values}) with its scores and rank (1 = best), best first: by `by`
    (RANK_BY: the IQM, robust to a quarter of outlying runs, or the mean, which counts every run, such as
    those that never learn), then the other, then the mean over all episodes."""
    scored = []
    for cell in cells:
        mine = rows[rows["cell"] == cell["name"]]
        scored.append({"cell": cell["name"], "values": cell["values"], **cell_scores(mine, cis=cis)})
    sign = 1.0 if higher_is_better else -1.0
    # ties (CartPole's many cells at 200) go to the faster learner: mean length over all episodes
    other = "mean" if by == "iqm" else "iqm"
    scored.sort(key=lambda s: (_best_first(s[by], sign), _best_first(s[other], sign),
                               _best_first(s["mean_all"], sign), s["cell"]))
    for rank, s in enumerate(scored, start=1):
        s["rank"] = rank
    return scored


def _best_first(x: float, sign: float) -> float:
    """An ascending sort key of score `x` (`sign` 1: higher is better, -1: lower is); NaN sorts last."""
    return math.inf if math.isnan(x) else -sign * x


def confirmation(rows: pd.DataFrame, cells: list[dict[str, Any]], higher_is_better: bool,
                 seed: int = stats.BOOTSTRAP_SEED, by: str = "iqm") -> dict[str, Any]:
    """The confirm phase: the confirmed cells ranked on their fresh runs, the best, and its probability
    of improvement over the runner-up with a paired bootstrap CI (None without a runner-up)."""
    ranked = rank_cells(rows, cells, higher_is_better, by)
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
    return paired_percentile_ci(x, y, lambda a, b: stats.probability_of_improvement(a, b, higher_is_better),
                                n_resamples, stats.CONFIDENCE, seed)


def search_ranking(rows: pd.DataFrame, cells: list[dict[str, Any]], higher_is_better: bool,
                   by: str = "iqm") -> dict[str, Any]:
    """ranking.json of the search phase's rows, its confirm phase still None."""
    return {"metric": "converged_mean", "higher_is_better": higher_is_better, **_by(by),
            "cells": rank_cells(rows, cells, higher_is_better, by), "confirm": None}


def _by(by: str) -> dict[str, str]:
    """ranking.json's "rank_by", written only when it is not the default IQM."""
    return {} if by == "iqm" else {"rank_by": by}


def halving_ranking(rung_rows: pd.DataFrame, cells: list[dict[str, Any]], higher_is_better: bool,
                    halving: dict[str, Any], by: str = "iqm") -> dict[str, Any]:
    """ranking.json of a successive-halving search from its "rungs" rows (one per cell, run and rung the
    cell reached, scored on its first `episodes` of that rung): every rung ranked with the cells it kept,
    and the search's ranking (`search_ranking`'s keys): the last rung's cells first, then those stopped at
    each earlier rung, each cell with the rung it reached and its scores there."""
    rungs = rung_selection(rung_rows, cells, higher_is_better, halving, by)
    ordered: list[dict[str, Any]] = []
    for entry in reversed(rungs):
        stopped = [s for s in entry["cells"] if s["cell"] in entry["kept"]] if entry is rungs[-1] else [
            s for s in entry["cells"] if s["cell"] not in entry["kept"]]
        ordered += [dict(s, rung=entry["rung"], episodes=entry["episodes"]) for s in stopped]
    for rank, s in enumerate(ordered, start=1):
        s["rank"] = rank
    return {"metric": "converged_mean", "higher_is_better": higher_is_better, **_by(by), "cells": ordered,
            "confirm": None,
            "halving": {k: halving[k] for k in ("eta", "rungs", "episodes", "survivors")}, "rungs": rungs}


def rung_selection(rung_rows: pd.DataFrame, cells: list[dict[str, Any]], higher_is_better: bool,
                   halving: dict[str, Any], by: str = "iqm", cis: bool = True) -> list[dict[str, Any]]:
    """Successive halving's selections, for every rung the rows hold: {"rung", "episodes", "cells" (the
    cells still in, ranked by `rank_cells` on that rung's rows), "kept" (the best ceil(n / eta), all at the
    last rung)}. The one rule: the sweep computes the survivors with it and the report reads them back.
    The ranks never use the CIs, so `cis=False` keeps the same selections."""
    alive, out = list(cells), []
    for rung, episodes in enumerate(halving["episodes"]):
        mine = rung_rows[rung_rows["rung"] == rung]
        if mine.empty:
            break
        ranked = rank_cells(mine, alive, higher_is_better, by, cis)
        keep = len(alive) if rung == len(halving["episodes"]) - 1 else math.ceil(len(alive) / halving["eta"])
        kept = {s["cell"] for s in ranked[:keep]}
        out.append({"rung": rung, "episodes": episodes, "cells": ranked, "kept": [c["name"] for c in alive
                                                                                    if c["name"] in kept]})
        alive = [c for c in alive if c["name"] in kept]
    return out


def confirm_phase(rows: pd.DataFrame, cells: list[dict[str, Any]], higher_is_better: bool, k: int,
                  seed: int | None, by: str = "iqm") -> dict[str, Any]:
    """ranking.json's "confirm": the confirm phase's `k` and run seed, and its `confirmation`."""
    return {"k": k, "seed": seed, **confirmation(rows, cells, higher_is_better, by=by)}


def format_ranking(ranking: dict[str, Any]) -> str:
    """The ranking table (and the confirmation) as plain text."""
    halving = ranking.get("halving")
    lines = [f"{'rank':>4}  {'cell':<32} {'IQM':>8} {'95% CI':>19} {'mean':>8} {'mean all':>8} "
             f"{'unsolved':>8} {'nonfinite':>9}" + (f" {'episodes':>8}" if halving else "")]
    for s in ranking["cells"]:
        ci = "[{:.1f}, {:.1f}]".format(*s["iqm_ci"])
        lines.append(f"{s['rank']:>4}  {s['cell']:<32} {s['iqm']:>8.1f} {ci:>19} {s['mean']:>8.1f} "
                     f"{s['mean_all']:>8.1f} {s['frac_unsolved']:>8.0%} {s['frac_nonfinite']:>9.0%}"
                     + (f" {s['episodes']:>8}" if halving else ""))
    if halving:
        lines.append(f"successive halving (ETA {halving['eta']}): rungs of {halving['episodes']} episodes, "
                     f"{' -> '.join(map(str, halving['survivors']))} cells; a cell is scored at the last rung "
                     "it reached")
    conf = ranking.get("confirm")
    if conf:
        lo, hi = conf["iqm_ci"]
        lines.append(f"confirmed best on fresh runs: {conf['confirmed_best']} IQM {conf['iqm']:.1f} "
                     f"[{lo:.1f}, {hi:.1f}]")
        if conf["runner_up"] is not None:
            plo, phi = conf["prob_improvement_ci"]
            lines.append(f"P(improvement over {conf['runner_up']}) = {conf['prob_improvement']:.2f} "
                         f"[{plo:.2f}, {phi:.2f}]")
    return "\n".join(lines)


# The read side: ranking.json as the sweep wrote it, for the report and the figures.

CELL_FIELDS = ("cell", "runs", "iqm", "iqm_ci", "mean", "mean_ci", "mean_all", "frac_unsolved", "frac_nonfinite",
               "rank")
CONFIRM_FIELDS = ("cells", "confirmed_best", "iqm", "iqm_ci", "mean", "mean_ci", "runner_up", "prob_improvement",
                  "prob_improvement_ci")


@dataclasses.dataclass(frozen=True)
class Ranking:
    """A sweep's ranking.json (`data`, as the sweep wrote it: NaN as None), its search cells as a table
    (`scores`, index: cell, sorted by rank) and where it came from (`source`: ranking.json or sweep.parquet)."""

    data: dict[str, Any]
    scores: pd.DataFrame
    source: str

    @property
    def confirm(self) -> dict[str, Any] | None:
        """ranking.json's "confirm" (None if no confirm phase ran)."""
        return self.data["confirm"]

    @property
    def chosen(self) -> str:
        """The confirmed best if a confirm phase ran, else the best-ranked search cell."""
        return str(self.confirm["confirmed_best"]) if self.confirm else str(self.scores.index[0])

    @property
    def how_chosen(self) -> str:
        return "confirmed best" if self.confirm else "best IQM"


def read_ranking(sweep: Sweep) -> Ranking:
    """ranking.json of `sweep`, checked, or without one the dict the sweep writes, computed from
    sweep.parquet by the same functions; GymlabError (one line naming ranking.json) if it is damaged."""
    data, source = sweep.ranking, RANKING_FILE
    if data is None:
        data, source = computed_ranking(sweep), "sweep.parquet"
    _check_ranking(sweep, data)
    return Ranking(data, _score_table(sweep, data["cells"]), source)


def computed_ranking(sweep: Sweep) -> dict[str, Any]:
    """What the sweep writes into ranking.json, from its sweep.parquet rows (the confirm phase's cells are
    those with confirm rows, its seed the one in their folders' config.yaml)."""
    higher, by = stats.higher_is_better(sweep.env_spec), sweep.rank_by
    if sweep.halving:
        ranking = halving_ranking(sweep.phase_rows("rungs"), sweep.spec["cells"], higher, sweep.halving, by)
    else:
        ranking = search_ranking(sweep.phase_rows("search"), sweep.spec["cells"], higher, by)
    rows = sweep.phase_rows("confirm")
    if not rows.empty:
        chosen = [c for c in sweep.spec["cells"] if str(c["name"]) in set(rows["cell"])]
        ranking["confirm"] = confirm_phase(rows, chosen, higher, sweep.spec.get("confirm"), sweep.confirm_seed(), by)
    return json_safe(ranking)


def _check_ranking(sweep: Sweep, data: dict[str, Any]) -> None:
    """GymlabError naming ranking.json unless every cell of the sweep has its scores and the confirm phase
    (if any) names a cell of the sweep."""
    file = sweep.path / RANKING_FILE
    cells = data.get("cells")
    entries = {str(c.get("cell")): c for c in cells if isinstance(c, dict)} if isinstance(cells, list) else {}
    for name in sweep.cells:
        if name not in entries:
            raise GymlabError(f"{file}: no scores for cell {name!r}")
        _fields(file, f"cell {name!r}", entries[name], CELL_FIELDS + (("rung", "episodes") if sweep.halving else ()))
    if sweep.halving and not (isinstance(data.get("rungs"), list) and all(
            isinstance(r, dict) and isinstance(r.get("cells"), list) and isinstance(r.get("kept"), list)
            for r in data["rungs"])):
        raise GymlabError(f"{file}: a halving sweep's ranking lacks its rungs (each with cells and kept)")
    confirm = data.get("confirm")
    if confirm is None:
        return
    _fields(file, "confirm", confirm, CONFIRM_FIELDS)
    if str(confirm["confirmed_best"]) not in sweep.cells:
        raise GymlabError(f"{file}: confirmed best {confirm['confirmed_best']!r} is not a cell of the sweep")
    try:
        _float(confirm["iqm"]), _pair(confirm["iqm_ci"])
        if confirm["prob_improvement"] is not None:
            _float(confirm["prob_improvement"]), _pair(confirm["prob_improvement_ci"])
        [int(c["runs"]) for c in confirm["cells"]]
    except (TypeError, ValueError, KeyError) as exc:
        raise GymlabError(f"{file}: confirm has a bad score ({exc})") from None


def _fields(file: Any, what: str, entry: Any, fields: tuple[str, ...]) -> None:
    missing = [f for f in fields if f not in entry] if isinstance(entry, dict) else list(fields)
    if missing:
        raise GymlabError(f"{file}: {what} lacks {', '.join(missing)}")


def _score_table(sweep: Sweep, cells: list[dict[str, Any]]) -> pd.DataFrame:
    """The search cells' scores (NaN for None), index: cell, sorted by rank; runs_finite counted from
    sweep.parquet (the scores themselves cover every run, finite or not)."""
    file = sweep.path / RANKING_FILE
    finite = sweep.phase_rows("search").groupby("cell")["finite"].sum()
    rows = {}
    for entry in cells:
        name = str(entry["cell"])
        try:
            rows[name] = {"rank": int(entry["rank"]), "runs": int(entry["runs"]),
                          "runs_finite": int(finite.get(name, 0)), "iqm": _float(entry["iqm"]),
                          "iqm_low": _pair(entry["iqm_ci"])[0], "iqm_high": _pair(entry["iqm_ci"])[1],
                          "mean": _float(entry["mean"]), "mean_low": _pair(entry["mean_ci"])[0],
                          "mean_high": _pair(entry["mean_ci"])[1],
                          **{k: _float(entry[k]) for k in ("mean_all", "frac_unsolved", "frac_nonfinite")},
                          **({k: int(entry[k]) for k in ("rung", "episodes")} if sweep.halving else {})}
        except (TypeError, ValueError) as exc:
            raise GymlabError(f"{file}: cell {name!r} has a bad score ({exc})") from None
    table = pd.DataFrame.from_dict(rows, orient="index").loc[list(sweep.cells)]
    return table.sort_values("rank", kind="stable")


def _float(value: Any) -> float:
    """A score as written: a number, or None for NaN."""
    if isinstance(value, bool) or not (value is None or isinstance(value, (int, float))):
        raise ValueError(f"{value!r} is not a number")
    return math.nan if value is None else float(value)


def _pair(value: Any) -> tuple[float, float]:
    """A CI as written: [low, high]."""
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise ValueError(f"{value!r} is not a [low, high] interval")
    return _float(value[0]), _float(value[1])
