"""The reproduction report: gymlab's numbers beside the study's, the conclusion test, ablations, faithfulness, figures.

Reads saved results folders only, and describes each by its own config.yaml. Wording is strict: only a
folder of the `study` preset with every value the study states is a reproduction (report/study.py:
`is_reproduction`); it is "reproduced" only when the study's converged mean lies inside gymlab's
bootstrap 95% CI of the converged mean over finite runs, otherwise "not reproduced" with the measured
number. Any other folder is "not a reproduction", with what sets it apart. Runs that became non-finite
are excluded and listed.
"""

from __future__ import annotations

import json
import shlex
from collections.abc import Sequence
from os import PathLike
from pathlib import Path

from gymlab.errors import GymlabError
from gymlab.plots.curves import draw_curves
from gymlab.plots.figures import plot_experiments
from gymlab.report.budget import budget_section
from gymlab.report.faithfulness import faithfulness_section
from gymlab.report.render import Block, Code, Heading, Image, Para, Table, to_html, to_markdown
from gymlab.report.render import number as _f
from gymlab.report.searches import reasons_section
from gymlab.report.study import (
    CONCLUSION,
    SOURCE,
    ci_fact,
    experiment_verdict,
    is_reproduction,
    setup_cell,
    setup_text,
    study_result,
)
from gymlab.report.sweep import sweep_section
from gymlab.stats import core as stats
from gymlab.store import results
from gymlab.store.files import output_folder
from gymlab.store.labels import difference_labels, display_name, varying_values
from gymlab.store.metadata import numerics_of
from gymlab.store.results import Results
from gymlab.store.sweep_folder import is_sweep, load_sweep

ALPHA = 0.05
AblationItem = str | PathLike | tuple[str, str | PathLike]


def _title(algo: str, env: str) -> str:
    """"REINFORCE on CartPole-v0"."""
    return f"{display_name(algo)} on {env}"


def _name(exp: Results) -> str:
    """The title of an experiment's algorithm and environment."""
    return exp.name


def _solve_cell(solve: dict) -> str:
    """"412 [300, inf]" for median and quartiles of episodes to solve."""
    if solve["n_runs"] == 0:
        return "—"
    fmt = lambda v: "not solved" if v is None else f"{v:.0f}"  # noqa: E731 - inf is serialised as None
    return f"{fmt(solve['median'])} [{fmt(solve['q25'])}, {fmt(solve['q75'])}]"


def _experiment_rows(exps: Sequence[Results], summaries: Sequence[dict]) -> list[list[str]]:
    """One row of the main table per experiment."""
    rows = []
    for exp, s in zip(exps, summaries):
        ref = study_result(exp.algo, exp.env)
        inside, _ = ci_fact(s, ref.converged_mean if ref else None)
        conv, solve = s["converged"], s["solve"]
        rows.append([
            _name(exp), exp.path.name, setup_cell(exp.config, ref), f"{s['runs_finite']}/{s['runs']}",
            f"{_f(conv['mean'])} ± {_f(conv['std'])}", f"[{_f(conv['ci_low'])}, {_f(conv['ci_high'])}]",
            f"{ref.converged_mean}" if ref else "—", inside,
            f"{solve['n_solved']}/{solve['n_runs']}", _solve_cell(solve),
        ])
    return rows


def experiments_section(exps: Sequence[Results], summaries: Sequence[dict]) -> list[Block]:
    """The table of converged means beside the study's, and one sentence per experiment."""
    blocks: list[Block] = [
        Heading(2, "Converged episode length: gymlab beside the study"),
        Para(f"Converged length of a run: mean length of its last {stats.WINDOW} episodes. Mean ± sample std "
             "over finite runs; 95% CI: bootstrap (BCa, 9999 resamples, fixed seed) of the mean over runs. "
             f"Solved: the trailing {stats.WINDOW}-episode mean meets the environment's criterion; episodes to "
             "solve counts episodes up to the last one of the first such window (median [quartiles]; unsolved "
             "runs rank last). A folder reproduces the study's experiment only with the study preset and every "
             "value the study states (setup: the study's)."),
        Table(["experiment", "folder", "setup", "finite runs", "gymlab mean ± std", "gymlab 95% CI", "study",
               "study in CI", "runs solved", "episodes to solve"], _experiment_rows(exps, summaries)),
    ]
    for exp, s in zip(exps, summaries):
        ref = study_result(exp.algo, exp.env)
        text = f"{_name(exp)} ({exp.path.name}): {experiment_verdict(exp.config, s, ref)}."
        if s["runs_nonfinite"]:
            text += (f" {len(s['runs_nonfinite'])} run(s) became non-finite and are excluded from every number: "
                     f"runs {', '.join(map(str, s['runs_nonfinite']))}.")
        blocks.append(Para(f"{text} {setup_text(exp.config, ref)}"))
    return blocks


def conclusion_section(exps: Sequence[Results]) -> tuple[list[Block], list[dict]]:
    """Per env with both algorithms: does DQN solve in fewer episodes than REINFORCE? (one-sided MWU)."""
    blocks: list[Block] = [Heading(2, "The study's conclusion"), Para(f"Claim: {CONCLUSION}."),
                           Para("Test: one-sided Mann–Whitney U that DQN's episodes to solve are smaller than "
                                "REINFORCE's, within the common budget (horizon: the shorter experiment's "
                                "episodes; a run that solves only later counts as unsolved) (finite runs; "
                                "unsolved runs rank last, tied with each other); "
                                f"supported when p < {ALPHA}. P(fewer): probability that a DQN run needs fewer "
                                "episodes than a REINFORCE run. P(better length): the same for converged length "
                                "in the environment's direction. With several folders of one algorithm on "
                                "an env, the first given is tested.")]
    rows, tested = [], []
    for env in dict.fromkeys(e.env for e in exps):
        dqn = next((e for e in exps if e.env == env and e.algo == "dqn"), None)
        rf = next((e for e in exps if e.env == env and e.algo == "reinforce"), None)
        if dqn is None or rf is None:
            continue
        c = stats.compare(dqn, rf)
        t = c["episodes_to_solve"]
        verdict = "supported" if t["p_less"] is not None and t["p_less"] < ALPHA else "not supported"
        tested.append({"env": env, "dqn": str(dqn.path), "reinforce": str(rf.path), **c, "verdict": verdict})
        rows.append([env, dqn.path.name, rf.path.name, str(c["horizon"]), _f(t["u"], 1), _f(t["p_less"], 4),
                     _f(t["prob_fewer"]), _f(c["prob_improvement_converged"]), verdict])
    if rows:
        blocks.append(Table(["env", "DQN folder", "REINFORCE folder", "horizon", "U", "p (one-sided)", "P(fewer)",
                             "P(better length)", "DQN solves in fewer episodes"], rows))
    else:
        blocks.append(Para("Not tested: no environment has both a DQN and a REINFORCE folder among the inputs."))
    return blocks, tested


_NOT_A_VARIANT = ("runs", "seed", "chunk_episodes")


def _change_label(base: Results, exp: Results) -> str:
    """"gamma=0.99, lr=0.001": what `exp`'s config changes relative to `base` (runs and seed aside)."""
    change = varying_values([base.config, exp.config], ignore=_NOT_A_VARIANT)[1]
    return ", ".join(f"{k.removeprefix('agent.')}={v}" for k, v in change.items()) or exp.path.name


def _ablation_groups(items: Sequence[AblationItem], baselines: Sequence[Results]):
    """[(algo, env, [(label, experiment, is_baseline)])] with labels from config differences if not given."""
    loaded = [(it[0], results.load(it[1])) if isinstance(it, tuple) else (None, results.load(it))
              for it in items]
    groups = []
    for key in dict.fromkeys((e.algo, e.env) for _, e in loaded):
        members = [(lab, e) for lab, e in loaded if (e.algo, e.env) == key]
        base = next((b for b in baselines if (b.algo, b.env) == key), None)
        if base is None:
            auto = difference_labels([e for _, e in members], ignore=_NOT_A_VARIANT)
            labelled = []
        else:  # a variant is named by what it changes relative to the baseline
            auto = [_change_label(base, e) for _, e in members]
            labelled = [(f"baseline ({base.config.get('preset') or 'study'} preset)", base, True)]
        labelled += [(lab or auto[i], e, False) for i, (lab, e) in enumerate(members)]
        groups.append((key[0], key[1], labelled))
    return groups


def ablation_section(items: Sequence[AblationItem], baselines: Sequence[Results], fig_dir: Path,
                     band: str) -> tuple[list[Block], list[dict]]:
    """Per (algo, env): a table of variants, a sentence on which contain the study's number, a figure."""
    if not items:
        return [], []
    blocks: list[Block] = [Heading(2, "Ablation")]
    out = []
    for algo, env, variants in _ablation_groups(items, baselines):
        ref = study_result(algo, env)
        rows, inside = [], []
        for label, exp, is_base in variants:
            s = stats.summarize(exp)
            mark, _ = ci_fact(s, ref.converged_mean if ref else None)
            conv = s["converged"]
            rows.append([label, exp.path.name, f"{s['runs_finite']}/{s['runs']}",
                         f"{_f(conv['mean'])} ± {_f(conv['std'])}", f"[{_f(conv['ci_low'])}, {_f(conv['ci_high'])}]",
                         f"{s['solve']['n_solved']}/{s['solve']['n_runs']}", mark])
            if mark == "yes" and not is_base:
                inside.append(label)
            out.append({"algo": algo, "env": env, "label": label, "baseline": is_base, "folder": str(exp.path),
                        "summary": s})
        blocks.append(Heading(3, _title(algo, env)))
        blocks.append(Table(["variant", "folder", "finite runs", "mean ± std", "95% CI", "runs solved",
                             "study in CI"], rows))
        if ref is None:
            blocks.append(Para("The study reports no number for this experiment."))
        elif inside:
            blocks.append(Para(f"The study's {ref.converged_mean} lies inside the 95% CI of: {'; '.join(inside)}."))
        else:
            blocks.append(Para(f"No variant has the study's {ref.converged_mean} inside its 95% CI: none does."))
        stem = fig_dir / f"ablation_report_{algo}_{env}"
        png = draw_curves([(lab, e) for lab, e, _ in variants], stem, band, f"{_title(algo, env)}: ablation")[0]
        blocks.append(Image(f"{_title(algo, env)}: ablation variants", png))
    return blocks, out


def _command(exp: Results) -> str | None:
    """The command recorded with a folder (metadata "command"/"argv", or config "command")."""
    for source in (exp.metadata, exp.config):
        if isinstance(source.get("command"), str):
            return source["command"]
        if isinstance(source.get("argv"), list):
            return shlex.join(map(str, source["argv"]))
    return None


def _versions(meta: dict) -> str:
    """"gymlab 0.1.0, jax 0.10.2, ..." from metadata.json."""
    v = meta.get("versions")
    if not isinstance(v, dict):
        v = {k: meta[k] for k in ("gymlab", "jax", "gymnasium", "python") if k in meta}
    return ", ".join(f"{k} {val}" for k, val in v.items()) or "not recorded"


def _machine(meta: dict) -> str:
    """"<cpu>, 16 cores, jax cpu x16" from metadata.json's machine (a dict or a string)."""
    m = meta.get("machine")
    if not isinstance(m, dict):
        return "—" if m is None else str(m)
    parts = [m.get("cpu"), m.get("cpu_count") and f"{m['cpu_count']} cores",
             m.get("jax_backend") and f"jax {m['jax_backend']} x{m.get('jax_devices', '?')}"]
    return ", ".join(str(p) for p in parts if p) or "—"


def details_section(exps: Sequence[Results], command: str | None) -> list[Block]:
    """Wall and compile time, versions, machine, status, and how to reproduce."""
    rows = [[_name(e), e.path.name, _f(e.metadata.get("wall_time_s"), 1), _f(e.metadata.get("compile_time_s"), 1),
             str(e.metadata.get("status", "—")), _machine(e.metadata), numerics_of(e.metadata), _versions(e.metadata)]
            for e in exps]
    blocks: list[Block] = [Heading(2, "Runs"), Table(["experiment", "folder", "wall time (s)", "compile time (s)",
                                                      "status", "machine", "numerics", "versions"], rows),
                           Heading(2, "Reproduce")]
    if command:
        return blocks + [Code(command)]
    recorded = [(e.path.name, _command(e)) for e in exps]
    if all(c is None for _, c in recorded):
        return blocks + [Para("No command was recorded in metadata.json or config.yaml, and none was given.")]
    return blocks + [Code("\n".join(f"# {name}\n{c or '(not recorded)'}" for name, c in recorded))]


def _experiment_blocks(exps: Sequence[Results], ablation_dirs: Sequence[AblationItem], fig_dir: Path,
                       command: str | None, band: str, budget: bool,
                       faithfulness: list[Block]) -> tuple[list[Block], dict]:
    """The sections of results folders (study numbers, conclusion, ablation, budget, `faithfulness`,
    figures, runs) and their summary."""
    summaries = [stats.summarize(e) for e in exps]
    blocks: list[Block] = [Para(f"Study: {SOURCE}."), *experiments_section(exps, summaries)]
    conclusion, tests = conclusion_section(exps)
    ablation, variants = ablation_section(ablation_dirs, exps, fig_dir, band)
    budgets, reached = budget_section([e.path for e in exps], fig_dir) if budget else ([], [])
    blocks += conclusion + ablation + budgets + faithfulness + [Heading(2, "Figures")]
    left_out: list[str] = []
    blocks += [Image(title, paths[0]) for title, paths in plot_experiments(exps, fig_dir, band, left_out)]
    blocks += [Para(f"{line}.") for line in left_out]
    blocks += details_section(exps, command)
    return blocks, {"experiments": [{"folder": str(e.path), "reproduction": is_reproduction(e.config, study_result(
        e.algo, e.env)), **s} for e, s in zip(exps, summaries)],
                    "conclusion_tests": tests, "ablation": variants, **({"budget": reached} if budget else {})}


def write_report(dirs: Sequence[str | PathLike], out_dir: str | PathLike, ablation_dirs: Sequence[AblationItem] = (),
                 command: str | None = None, band: str = "std", budget: bool = False,
                 faithfulness: str | PathLike | None = None) -> tuple[Path, Path]:
    """report.md, report.html (self-contained), summary.json and figures/ in `out_dir` from results folders;
    a sweep folder (one holding sweep.yaml) among `dirs` gets a sweep section, and the study's stated
    step-size reasons are tested on the sweeps that hold their cells. `budget`: a budget-sensitivity
    section of the results folders. `faithfulness`: a faithfulness.json to render as a section (a path
    with no file there: a line saying how to make one)."""
    if not dirs:
        raise GymlabError("no results folder given")
    out = output_folder(out_dir)  # a file there is refused before anything is read
    sweeps = [load_sweep(d) for d in dirs if is_sweep(d)]
    exps = results.load_all([d for d in dirs if not is_sweep(d)]) if len(sweeps) < len(dirs) else []
    faithful, faithful_summary = faithfulness_section(faithfulness) if faithfulness is not None else ([], None)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise GymlabError(f"{out}: cannot create the report folder: {exc.strerror}") from None
    title = "gymlab reproduction report" if exps else "gymlab sweep report"
    blocks: list[Block] = [Heading(1, title)]
    summary: dict = {}
    if exps:
        body, summary = _experiment_blocks(exps, ablation_dirs, out / "figures", command, band, budget, faithful)
        blocks += body
    for sweep in sweeps:
        body, sweep_summary = sweep_section(sweep, out / "figures", band)
        blocks += body
        summary.setdefault("sweeps", []).append(sweep_summary)
    reasons, tested = reasons_section(sweeps)
    blocks += reasons + ([] if exps else faithful)
    if tested:
        summary["study_reasons"] = tested
    if faithful_summary is not None:
        summary["faithfulness"] = faithful_summary
    md, page = out / "report.md", out / "report.html"
    md.write_text(to_markdown(blocks, out))
    page.write_text(to_html(blocks, title))
    (out / "summary.json").write_text(json.dumps(summary, indent=2, allow_nan=False))
    return md, page
