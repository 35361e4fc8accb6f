"""The sweep section of a report: the ranking of a sweep folder's cells, the confirmed best, the figures.

Reads the sweep folder only (sweep.yaml, sweep.parquet, ranking.json if present, cells/): the scores are
ranking.json's, or computed from sweep.parquet as `gymlab.stats.sweep_read` documents.
"""

from __future__ import annotations

import math
from pathlib import Path

from gymlab.stats import core as stats
from gymlab.store.folders import display_name
from gymlab.plots.sweep import draw_sweep, value_label
from gymlab.store.sweep_folder import Sweep
from gymlab.stats.sweep_read import Scored, score_sweep
from gymlab.report.render import Block, Heading, Image, Para, Table
from gymlab.report.render import number as _f


def _with_ci(value: float, low: float, high: float) -> str:
    """"187.30 [180.10, 193.00]"."""
    return f"{_f(value)} [{_f(low)}, {_f(high)}]"


def ranking_rows(sweep: Sweep, scored: Scored) -> list[list[str]]:
    """One row per cell, best first: rank, cell, values, runs, IQM [CI], mean [CI], mean_all, fractions."""
    rows = []
    for cell, s in scored.scores.iterrows():
        mark = " (chosen)" if cell == scored.chosen else ""
        rows.append([str(int(s["rank"])), f"{cell}{mark}", *(value_label(sweep.cells[cell][k]) for k in sweep.keys),
                     f"{int(s['runs_finite'])}/{int(s['runs'])}", _with_ci(s["iqm"], s["iqm_low"], s["iqm_high"]),
                     _with_ci(s["mean"], s["mean_low"], s["mean_high"]), _f(s["mean_all"]),
                     _f(s["frac_unsolved"]), _f(s["frac_nonfinite"])])
    return rows


def _setup(sweep: Sweep) -> str:
    """One sentence on what was swept and how."""
    spec = sweep.spec
    preset = ", ".join(f"{k}={value_label(sweep.preset_value(k))}" for k in sweep.keys if sweep.preset_value(k) is not None)
    return (f"{display_name(sweep.algo)} on {sweep.env}, preset {spec.get('preset') or 'default'}"
            + (f" ({preset})" if preset else "") + f": {spec.get('mode', 'grid')} over {', '.join(sweep.keys)}, "
            f"{len(sweep.cells)} cells x {spec['runs']} runs x {spec['episodes']} episodes, seed {spec.get('seed', '?')}; "
            "every cell uses the same run keys (paired runs).")


def _choice(sweep: Sweep, scored: Scored) -> str:
    """The sentences on the choice: the confirmed best with its CI and P(improvement), or why there is none."""
    scores, best = scored.scores, scored.scores.index[0]
    c = scored.confirmed
    if c is None:
        return (f"No confirm phase ran: the choice is the best search cell, {best} (IQM "
                f"{_with_ci(scores.loc[best, 'iqm'], scores.loc[best, 'iqm_low'], scores.loc[best, 'iqm_high'])}). "
                "Its score is biased upward by the selection itself (winner's curse); rerun with --confirm K to "
                "score the top cells on fresh run keys.")
    text = (f"Confirmed best (top cells re-run on fresh run keys disjoint from the search's; scores from "
            f"{c['source']}): {c['best']}, IQM {_with_ci(c['iqm'], *c['iqm_ci'])}"
            + (f" over {c['runs']} runs" if c.get("runs") else "") + ".")
    if c.get("runner_up") and c.get("prob_improvement") is not None:
        low, high = c["prob_ci"] or (math.nan, math.nan)
        text += (f" P(improvement) over the runner-up {c['runner_up']}: {_f(c['prob_improvement'])} "
                 f"[{_f(low)}, {_f(high)}] (probability that a run of the best beats a paired run of the "
                 "runner-up; 0.5: no difference).")
        if low <= 0.5 <= high:
            text += " Its CI contains 0.5: the confirm phase does not tell the two apart."
    text += (" The search's best cell is confirmed." if c["best"] == best
             else f" The search ranked {best} first; on fresh runs {c['best']} is better.")
    return text


def _preset_rank(sweep: Sweep, scored: Scored) -> str:
    """Where the preset's values rank, if they are a cell of the sweep."""
    preset = {k: value_label(sweep.preset_value(k)) for k in sweep.keys}
    for cell, values in sweep.cells.items():
        if all(value_label(values[k]) == preset[k] for k in sweep.keys):
            return f" The preset's values ({cell}) rank #{int(scored.scores.loc[cell, 'rank'])} of {len(scored.scores)}."
    return ""


def sweep_section(sweep: Sweep, fig_dir: Path, band: str = "std") -> tuple[list[Block], dict]:
    """The blocks of one sweep (heading, setup, ranking table, choice, figures) and its JSON summary."""
    scored = score_sweep(sweep)
    goal = "longer" if stats.higher_is_better(sweep.env_spec) else "shorter"
    blocks: list[Block] = [
        Heading(2, f"Sweep: {display_name(sweep.algo)} on {sweep.env} ({sweep.path.name})"),
        Para(_setup(sweep)),
        Para(f"Converged length of a run: mean length of its last {stats.WINDOW} episodes. Per cell, over the runs "
             "that stayed finite: IQM (mean of the middle 50%) and mean, each with a bootstrap 95% CI; the mean "
             "length over all episodes (low for CartPole / high for Acrobot: too slow); the fractions of all runs "
             f"that never solved and that went non-finite (unstable). Ranked by IQM, {goal} is better "
             f"(scores from {'ranking.json' if sweep.ranking else 'sweep.parquet'})."),
        Table(["rank", "cell", *sweep.keys, "finite runs", "IQM [95% CI]", "mean [95% CI]", "mean over all episodes",
               "frac never solved", "frac non-finite"], ranking_rows(sweep, scored)),
        Para(_choice(sweep, scored) + _preset_rank(sweep, scored)),
    ]
    blocks += [Image(f"{sweep.path.name}: {title}", paths[0]) for title, paths in draw_sweep(sweep, fig_dir, band,
                                                                                            scored=scored)]
    table = scored.scores.reset_index(names="cell")
    summary = {"folder": str(sweep.path), "algo": sweep.algo, "env": sweep.env, "keys": sweep.keys,
               "chosen": scored.chosen, "ranking": table.to_dict(orient="records"),
               "confirmed": {k: v for k, v in (scored.confirmed or {}).items() if k != "scores"} or None}
    return blocks, stats._jsonable(summary)
