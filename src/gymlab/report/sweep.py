"""The sweep section of a report: the ranking of a sweep folder's cells (with successive halving, the rungs),
the confirmed best, the figures.

Reads the sweep folder only (sweep.yaml, sweep.parquet, ranking.json, cells/): every score is the one the
sweep wrote into ranking.json (confirm phase included); a folder without ranking.json gets the same dict
computed from sweep.parquet by the sweep's own functions (`gymlab.stats.sweep_scores.read_ranking`).
"""

from __future__ import annotations

import math
from pathlib import Path

from gymlab.plots.sweep import draw_sweep, value_label
from gymlab.report.render import Block, Heading, Image, Para, Table
from gymlab.report.render import number as _f
from gymlab.stats import core as stats
from gymlab.stats.sweep_scores import Ranking, read_ranking
from gymlab.store.files import json_safe
from gymlab.store.labels import display_name
from gymlab.store.sweep_folder import Sweep


def _with_ci(value: float, low: float, high: float) -> str:
    """"187.30 [180.10, 193.00]"."""
    return f"{_f(value)} [{_f(low)}, {_f(high)}]"


def ranking_rows(sweep: Sweep, ranking: Ranking) -> list[list[str]]:
    """One row per cell, best first: rank, cell, values, runs, IQM [CI], mean [CI], mean_all, fractions."""
    rows, values = [], sweep.cell_values
    for cell, s in ranking.scores.iterrows():
        mark = " (chosen)" if cell == ranking.chosen else ""
        rows.append([str(int(s["rank"])), f"{cell}{mark}", *(value_label(values[cell][k]) for k in sweep.keys),
                     f"{int(s['runs_finite'])}/{int(s['runs'])}", _with_ci(s["iqm"], s["iqm_low"], s["iqm_high"]),
                     _with_ci(s["mean"], s["mean_low"], s["mean_high"]), _f(s["mean_all"]),
                     _f(s["frac_unsolved"]), _f(s["frac_nonfinite"]),
                     *([f"{int(s['rung']) + 1} ({int(s['episodes'])})"] if sweep.halving else [])])
    return rows


def halving_text(sweep: Sweep, ranking: Ranking) -> str:
    """Successive halving's plan, each rung's survivors and the episodes it trained against a full search."""
    plan = sweep.halving
    runs = int(sweep.spec["runs"])
    trained = sum(int(e) for e in ranking.scores["episodes"]) * runs
    full = len(sweep.cells) * int(sweep.spec["episodes"]) * runs
    kept = "; ".join(f"rung {r['rung'] + 1} ({r['episodes']} episodes): {len(r['cells'])} cells, kept "
                     f"{len(r['kept'])}" for r in ranking.data["rungs"])
    return (f"Successive halving (ETA {plan['eta']}, {plan['rungs']} rungs): every cell trained to "
            f"{plan['episodes'][0]} episodes, then the best ceil(n / {plan['eta']}) by the ranking's IQM of what "
            f"they had so far continued to the next rung, bit for bit as if trained whole. {kept}. A cell is "
            f"ranked at the last rung it reached (later rungs first; the table's last column). Episodes trained: "
            f"{trained} of the {full} a full search would train ({_f(trained / full)}).")


def _setup(sweep: Sweep) -> str:
    """One sentence on what was swept and how."""
    spec = sweep.spec
    preset = ", ".join(f"{k}={value_label(sweep.preset_value(k))}" for k in sweep.keys
                       if sweep.preset_value(k) is not None)
    return (f"{display_name(sweep.algo)} on {sweep.env}, preset {spec.get('preset') or 'default'}"
            + (f" ({preset})" if preset else "") + f": {spec.get('mode', 'grid')} over {', '.join(sweep.keys)}, "
            f"{len(sweep.cells)} cells x {spec['runs']} runs x {spec['episodes']} episodes, "
            f"seed {spec.get('seed', '?')}; "
            "every cell uses the same run keys (paired runs).")


def _choice(sweep: Sweep, ranking: Ranking) -> str:
    """The sentences on the choice: the confirmed best with its CI and P(improvement), or why there is none."""
    scores, best = ranking.scores, ranking.scores.index[0]
    c = ranking.confirm
    if c is None:
        return (f"No confirm phase ran: the choice is the best search cell, {best} (IQM "
                f"{_with_ci(scores.loc[best, 'iqm'], scores.loc[best, 'iqm_low'], scores.loc[best, 'iqm_high'])}). "
                "Its score is biased upward by the selection itself (winner's curse); rerun with --confirm K to "
                "score the top cells on fresh run keys.")
    chosen = str(c["confirmed_best"])
    runs = next((e["runs"] for e in c["cells"] if str(e.get("cell")) == chosen), None)
    text = (f"Confirmed best (top cells re-run on fresh run keys disjoint from the search's; scores from "
            f"{ranking.source}): {chosen}, IQM {_with_ci(_json_float(c['iqm']), *_ci(c['iqm_ci']))}"
            + (f" over {runs} runs" if runs else "") + ".")
    if c["runner_up"] is not None and c["prob_improvement"] is not None:
        low, high = _ci(c["prob_improvement_ci"])
        text += (f" P(improvement) over the runner-up {c['runner_up']}: {_f(c['prob_improvement'])} "
                 f"[{_f(low)}, {_f(high)}] (probability that a run of the best beats a paired run of the "
                 "runner-up; 0.5: no difference).")
        if low <= 0.5 <= high:
            text += " Its CI contains 0.5: the confirm phase does not tell the two apart."
    text += (" The search's best cell is confirmed." if chosen == best
             else f" The search ranked {best} first; on fresh runs {chosen} is better.")
    return text


def _json_float(value: float | None) -> float:
    """A number of ranking.json (None: NaN)."""
    return math.nan if value is None else float(value)


def _ci(pair: list | None) -> tuple[float, float]:
    """A [low, high] of ranking.json (None: NaN)."""
    return (math.nan, math.nan) if pair is None else (_json_float(pair[0]), _json_float(pair[1]))


def _preset_rank(sweep: Sweep, ranking: Ranking) -> str:
    """Where the preset's values rank, if they are a cell of the sweep."""
    preset = {k: value_label(sweep.preset_value(k)) for k in sweep.keys}
    for cell, values in sweep.cell_values.items():
        if all(value_label(values[k]) == preset[k] for k in sweep.keys):
            return (f" The preset's values ({cell}) rank #{int(ranking.scores.loc[cell, 'rank'])} "
                    f"of {len(ranking.scores)}.")
    return ""


def sweep_section(sweep: Sweep, fig_dir: Path, band: str = "std") -> tuple[list[Block], dict]:
    """The blocks of one sweep (heading, setup, ranking table, choice, figures) and its JSON summary."""
    ranking = read_ranking(sweep)
    goal = "longer" if stats.higher_is_better(sweep.env_spec) else "shorter"
    blocks: list[Block] = [
        Heading(2, f"Sweep: {display_name(sweep.algo)} on {sweep.env} ({sweep.path.name})"),
        Para(_setup(sweep)),
        Para(f"Converged length of a run: mean length of its last {stats.WINDOW} episodes. Per cell, over all its "
             "runs (a run that went non-finite keeps the lengths it played, so instability costs the cell): IQM "
             "(mean of the middle 50%) and mean, each with a bootstrap 95% CI; the mean length over all episodes "
             "(low for CartPole / high for Acrobot: too slow); the fractions of the runs that never solved and "
             f"that went non-finite (unstable). Ranked by {'the mean' if sweep.rank_by == 'mean' else 'IQM'}, "
             f"{goal} is better (scores from {ranking.source})."),
        *([Para(halving_text(sweep, ranking))] if sweep.halving else []),
        Table(["rank", "cell", *sweep.keys, "finite runs", "IQM [95% CI]", "mean [95% CI]", "mean over all episodes",
               "frac never solved", "frac non-finite", *(["rung (episodes)"] if sweep.halving else [])],
              ranking_rows(sweep, ranking)),
        Para(_choice(sweep, ranking) + _preset_rank(sweep, ranking)),
    ]
    blocks += [Image(f"{sweep.path.name}: {title}", paths[0]) for title, paths in draw_sweep(sweep, fig_dir, band,
                                                                                            ranking=ranking)]
    table = ranking.scores.reset_index(names="cell")
    summary = {"folder": str(sweep.path), "algo": sweep.algo, "env": sweep.env, "keys": sweep.keys,
               "chosen": ranking.chosen, "scores_from": ranking.source, "ranking": table.to_dict(orient="records"),
               "confirmed": ranking.confirm}
    return blocks, json_safe(summary)
