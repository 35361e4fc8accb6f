"""The budget-sensitivity section: per (algo, env), the converged length against the episode budget
with the study's number, and at what budget, if any, each folder reaches it (`gymlab.plots.budget`)."""

from __future__ import annotations

from collections.abc import Sequence
from os import PathLike
from pathlib import Path

from gymlab.plots.budget import budget_gap, budget_reached, draw_budget
from gymlab.report.render import Block, Heading, Image, Para
from gymlab.report.study import study_result
from gymlab.stats import core as stats
from gymlab.store import results
from gymlab.store.files import json_safe


def _reached(name: str, reached: dict, episodes: int) -> str:
    """"rf-ac: inside the CI from B = 1100, mean reaches it at B = 2400"."""
    inside, mean = reached["first_in_ci"], reached["first_mean_reaches"]
    return (f"{name}: " + (f"inside the 95% CI first at B = {inside}" if inside
                           else f"never inside the 95% CI within {episodes} episodes")
            + (f", mean at least as good first at B = {mean}" if mean else ", mean never as good"))


def budget_section(dirs: Sequence[str | PathLike], fig_dir: Path) -> tuple[list[Block], list[dict]]:
    """Per (algo, env) among the results folders `dirs`: the budget figure and a sentence per folder on
    the first budget at which the study's number lies inside gymlab's CI and the mean reaches it; a folder
    with no curve to draw (`budget_gap`) is left out with a line saying why."""
    exps = [results.load(d) for d in dirs]
    blocks: list[Block] = [Heading(2, "Budget sensitivity"), Para(
        "Converged length had every run stopped after B episodes (mean of its last "
        f"{stats.WINDOW} episodes up to B), mean over finite runs with a bootstrap 95% CI, against B.")]
    out = []
    for algo, env in dict.fromkeys((e.algo, e.env) for e in exps):
        group = []
        for e in (e for e in exps if (e.algo, e.env) == (algo, env)):
            if (gap := budget_gap(e)) is None:
                group.append(e)
            else:
                blocks.append(Para(f"{e.name} ({e.path.name}): no budget figure, {gap}."))
                out.append({"algo": algo, "env": env, "folder": str(e.path), "left_out": gap})
        if not group:
            continue
        ref = study_result(algo, env)
        series = [(f"{e.path.name}, {e.records['episode'].nunique()} episodes", e) for e in group]
        stem = fig_dir / f"budget_{algo}_{env}"
        label = f"study ({ref.section})" if ref else "study"
        paths, curves = draw_budget(series, stem, ref.converged_mean if ref else None, label)
        text = (f"{group[0].name}: the study reports no number." if ref is None
                else f"{group[0].name}, study {ref.converged_mean}: ")
        items = []
        for e, curve in zip(group, curves):
            reached = (budget_reached(curve, ref.converged_mean, stats.higher_is_better(e.env_spec))
                       if ref else {"first_in_ci": None, "first_mean_reaches": None})
            items.append(_reached(e.path.name, reached, int(curve["budget"].iloc[-1])))
            out.append({"algo": algo, "env": env, "folder": str(e.path), **reached,
                        "curve": curve.to_dict(orient="list")})
        blocks += [Para(text + ("; ".join(items) + "." if ref else "")),
                   Image(f"{group[0].name}: converged length against the episode budget", paths[0])]
    return blocks, json_safe(out)
