"""The section on the study's step-size searches: each reason the study gives (`stats.claims`)
tested on the cells of a sweep folder over the tied REINFORCE rates (alpha_theta = alpha_w)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import pandas as pd

from gymlab.report.render import Block, Heading, Para, Table
from gymlab.report.render import number as _f
from gymlab.stats import claims
from gymlab.stats import core as stats
from gymlab.store import results
from gymlab.store.files import json_safe
from gymlab.store.labels import display_name
from gymlab.store.sweep_folder import Sweep, as_number

RATE_KEYS = ("lr_policy", "lr_value")
MEASURES = {"unstable": "runs never solved or non-finite", "fluctuation": f"std of the last {stats.WINDOW} lengths",
            "mean_all": "mean length over all episodes", "episodes_to_solve": "episodes to solve"}


def rate_cell(sweep: Sweep, rate: float) -> str | None:
    """The name of the cell whose policy and value step sizes are both `rate`, if the sweep has one."""
    for name, values in sweep.cell_values.items():
        got = [as_number(values.get(k, sweep.preset_value(k))) for k in RATE_KEYS]
        if all(g is not None and math.isclose(g, rate, rel_tol=1e-9) for g in got):
            return name
    return None


def _measures(sweep: Sweep, cell: str) -> pd.DataFrame:
    return claims.run_measures(results.load_records(sweep.cell_dir(cell)), sweep.env_spec)


def _describe(measure: str, t: dict) -> str:
    """"0.30 vs 0.05 (p = 0.04, difference 0.25)" or "P(worse) = 0.70 (U = 280, p = 0.02)"."""
    if "frac" in t:
        return (f"{MEASURES[measure]}: {_f(t['frac'])} vs {_f(t['frac_ref'])} "
                f"(Fisher p = {_f(t['p'], 4)}, difference {_f(t['effect'])})")
    return f"{MEASURES[measure]}: P(worse) = {_f(t['effect'])} (U = {_f(t['u'], 1)}, p = {_f(t['p'], 4)})"


def reasons_section(sweeps: Sequence[Sweep]) -> tuple[list[Block], list[dict]]:
    """A table of every claim whose two cells some sweep in `sweeps` holds; nothing if none does."""
    rows, out = [], []
    for claim in claims.CLAIMS:
        for sweep in sweeps:
            if (sweep.algo, sweep.env) != (claim.algo, claim.env):
                continue
            worse, ref = rate_cell(sweep, claim.value), rate_cell(sweep, claim.reference)
            if worse is None or ref is None:
                continue
            res = claims.check_claim(claim.kind, _measures(sweep, worse), _measures(sweep, ref),
                                     stats.higher_is_better(sweep.env_spec))
            rows.append([f"{display_name(claim.algo)} {claim.env} ({claim.section})", claim.quote,
                         f"{claim.value:g} vs {claim.reference:g} ({sweep.path.name})",
                         *(_describe(m, t) for m, t in res["tests"].items()), res["verdict"]])
            out.append({"algo": claim.algo, "env": claim.env, "section": claim.section, "kind": claim.kind,
                        "value": claim.value, "reference": claim.reference, "sweep": str(sweep.path),
                        "cell": worse, "reference_cell": ref, **res})
            break
    if not rows:
        return [], []
    blocks: list[Block] = [
        Heading(2, "The study's step-size searches: its stated reasons tested"),
        Para("Each reason compares the cell the study rejected with the one it kept, on the same run keys. "
             "\"Unstable\": the fraction of runs that never solve or go non-finite (one-sided Fisher exact "
             f"test) and the within-run fluctuation, the std of a run's last {stats.WINDOW} episode lengths "
             "(one-sided Mann–Whitney U; a run stuck at the time limit does not fluctuate, the first measure "
             "counts it). \"Too slow\": the mean length over all episodes and the episodes to "
             "solve (unsolved last), each one-sided Mann–Whitney U in the environment's worse direction. "
             "P(worse): the probability that a run of the rejected cell is worse than one of the kept cell "
             f"(ties half). Supported when either p < {claims.ALPHA}/2 (Bonferroni over the two measures)."),
        Table(["experiment", "study's reason", "cells", "measure 1", "measure 2", "verdict"], rows),
    ]
    return blocks, json_safe(out)
