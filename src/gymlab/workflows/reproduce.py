"""The study's reproduction workflow (the `gymlab reproduce` command: cli/reproduce.py): four experiments, \
the ablation that explains them, figures and report.

Layout of the output folder::

    OUT/reinforce-CartPole-v0/ ...          the four study experiments (results folders)
    OUT/ablations/<algo>-<env>-<variant>/   the ablation variants, fewer runs each
    OUT/searches/<algo>-<env>-alpha/        the study's step-size searches (sweep folders, tied rates)
    OUT/figures/                            the study's figures, comparisons, the ablation figures
    OUT/faithfulness.json                   optimizer and update parity with PyTorch, validation verdicts
    OUT/validation/<name>/                  `gymlab validate --reference pytorch` folders (run by the user)
    OUT/report.md, OUT/report.html, OUT/summary.json   gymlab's numbers beside the study's

Every folder is an ordinary results folder, so an interrupted `reproduce` resumes where it stopped.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from gymlab.configs import experiment as config_mod
from gymlab.configs.experiment import ExperimentConfig
from gymlab.errors import ExperimentError
from gymlab.experiments.runner import run_experiment
from gymlab.faithfulness import record as faithfulness_mod
from gymlab.report.build import write_report
from gymlab.store.files import output_folder
from gymlab.store.metadata import recorded_command
from gymlab.sweeps import run as sweep_mod
from gymlab.sweeps import spec as sweep_spec


@dataclasses.dataclass(frozen=True)
class Planned:
    """One experiment of the plan: `algo` on `env` with a preset and `--set`-style overrides."""

    algo: str
    env: str
    episodes: int
    preset: str = "study"
    overrides: tuple[tuple[str, str], ...] = ()
    label: str = "study"

    @property
    def folder(self) -> str:
        return f"{self.algo}-{self.env}" if self.label == "study" else f"{self.algo}-{self.env}-{self.label}"

    def describe(self, baseline: Planned) -> str:
        """What this variant changes relative to `baseline`, short enough for a legend."""
        changes = [f"{k}={v}" for k, v in self.overrides]
        if self.preset != baseline.preset:
            changes.insert(0, f"preset={self.preset} (values: gymlab presets)")
        if self.episodes != baseline.episodes:
            changes.append(f"episodes={self.episodes}")
        return ", ".join(changes) or self.label


# Episode budgets: the study gives none. Each is long enough for the mean curve to flatten, measured
# with `gymlab train ALGO ENV --runs 20 --episodes N` (README, "The reproduction"): REINFORCE CartPole
# levels off near 195 by episode ~800; REINFORCE Acrobot keeps improving to ~2000 (one run in twenty
# never reaches the goal); DQN Acrobot levels off near 107 by ~250; DQN CartPole (study preset)
# collapses once epsilon reaches its floor, then creeps up (its longer budget is an ablation variant).
STUDY_PLAN: tuple[Planned, ...] = (
    Planned("reinforce", "CartPole-v0", 1000),
    Planned("reinforce", "Acrobot-v1", 2000),
    Planned("dqn", "CartPole-v0", 500),
    Planned("dqn", "Acrobot-v1", 300),
)

# The variants that measurement shows to matter, each against its study experiment: for DQN on
# CartPole, the discount, bootstrapping at the time limit, the step size and width, the budget, the
# mini-batch drawn with replacement (the study's is without, as the tutorial's random.sample), and the
# `tuned` preset its search found (docs/tuning.md); for REINFORCE on Acrobot, the budget.
ABLATION_PLAN: tuple[Planned, ...] = (
    Planned("dqn", "CartPole-v0", 500, overrides=(("gamma", "0.99"),), label="gamma0.99"),
    Planned("dqn", "CartPole-v0", 500, overrides=(("bootstrap_on_truncation", "false"),),
            label="no-bootstrap-at-truncation"),
    Planned("dqn", "CartPole-v0", 500, overrides=(("gamma", "0.99"), ("lr", "0.001"), ("hidden", "128,128")),
            label="gamma0.99-lr1e-3-wide"),
    Planned("dqn", "CartPole-v0", 1500, label="1500-episodes"),
    Planned("dqn", "CartPole-v0", 500, overrides=(("sample_replacement", "true"),), label="sampled-with-replacement"),
    Planned("dqn", "CartPole-v0", 450, preset="tuned", label="tuned"),  # the preset's own budget (docs/tuning.md)
    Planned("reinforce", "Acrobot-v1", 4000, label="4000-episodes"),
)


# The study's searches over the REINFORCE step size (alpha_theta = alpha_w, so the two rates are tied),
# each with its study experiment's budget and seed: the study's value is a cell equal to the study
# experiment bit for bit (same config, same run keys). Section 4.1 names no higher rate; 2e-3 and 5e-3
# are gymlab's. stats.claims tests the reasons the study gives.
TIED_RATES = "lr_policy,lr_value"
_BUDGET = {(p.algo, p.env): p.episodes for p in STUDY_PLAN}
SEARCH_PLAN: tuple[tuple[str, str, int, tuple[float, ...]], ...] = (
    ("reinforce", "Acrobot-v1", _BUDGET["reinforce", "Acrobot-v1"], (5e-4, 8e-4, 1e-3)),
    ("reinforce", "CartPole-v0", _BUDGET["reinforce", "CartPole-v0"], (1e-3, 2e-3, 5e-3)),
)


def plan_searches(runs: int = 20, seed: int = 0, episodes: int | None = None) -> list[tuple[Path, dict]]:
    """(relative folder, resolved sweep spec) of each of the study's searches, validated up front."""
    out = []
    for algo, env, budget, rates in SEARCH_PLAN:
        request = sweep_spec.SweepRequest(
            algo, env, preset="study", grid={TIED_RATES: list(rates)},
            overrides=[("runs", runs), ("seed", seed), ("episodes", min(budget, episodes) if episodes else budget)])
        out.append((Path("searches") / f"{algo}-{env}-alpha", sweep_spec.resolve_spec(request)))
    return out


def _resolve(p: Planned, runs: int, seed: int, episodes: int | None) -> ExperimentConfig:
    overrides = [*p.overrides, ("runs", str(runs)), ("seed", str(seed)),
                 ("episodes", str(min(p.episodes, episodes) if episodes else p.episodes))]
    return config_mod.resolve_config(p.algo, p.env, preset=p.preset, overrides=overrides)


def plan(runs: int = 20, ablation_runs: int = 5, seed: int = 0, episodes: int | None = None,
         ablations: bool = True) -> list[tuple[Path, ExperimentConfig, str | None]]:
    """(relative folder, resolved config, ablation label or None) of every experiment, validated up front."""
    if episodes is not None and (isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1):
        raise ExperimentError(f"episodes must be a whole number >= 1, got {episodes!r}")  # 0 would mean no cap
    items: list[tuple[Path, ExperimentConfig, str | None]] = [
        (Path(p.folder), _resolve(p, runs, seed, episodes), None) for p in STUDY_PLAN]
    if ablations and ablation_runs > 0:
        baseline = {(p.algo, p.env): p for p in STUDY_PLAN}
        items += [(Path("ablations") / p.folder, _resolve(p, ablation_runs, seed, episodes),
                   p.describe(baseline[p.algo, p.env])) for p in ABLATION_PLAN]
    return items


def reproduce(out: str | Path, runs: int = 20, ablation_runs: int = 5, seed: int = 0,
              episodes: int | None = None, ablations: bool = True, quiet: bool = False,
              tensorboard: str | Path | None = None, backend: Any = None, searches: bool = True,
              faithfulness: bool = True, validations: Sequence[str | Path] = ()) -> dict:
    """Run (or resume) every planned experiment under `out`, then draw the figures and write the report.

    `backend` trains each experiment's runs (default: this process; see backends.local.open_backend).
    `searches`: also the study's step-size searches (`SEARCH_PLAN`, `runs` runs per cell, on `backend` too),
    each reason the study gives tested on them in the report. The report has a budget-sensitivity section.

    `faithfulness`: measure OUT/faithfulness.json (faithfulness.record: the optimizer check, update
    parity when torch is installed, and the `gymlab validate` results of `validations` (folders or
    validation.json files) and of OUT/validation/*/); the report renders the record found there.

    With `tensorboard`, experiment OUT/<folder> writes its events to TENSORBOARD/<folder>. Returns
    {"report_md", "report_html", "figures": paths, "folders": every experiment's folder, "searches": the
    search sweep folders, "faithfulness": the record's path or None}.
    """
    out = output_folder(out)  # a file there is refused before anything trains
    items = plan(runs, ablation_runs, seed, episodes, ablations)
    sweeps = plan_searches(runs, seed, episodes) if searches else []
    # read before anything trains: a bad --validation is refused up front
    checked = faithfulness_mod.collect_validations(out, validations)
    for i, (folder, exp_config, _) in enumerate(items, 1):
        if not quiet:
            print(f"[{i}/{len(items)}] {exp_config.algo} on {exp_config.env} ({exp_config.preset}, {folder}): "
                  f"{exp_config.runs} runs x {exp_config.episodes} episodes", flush=True)
        run_experiment(exp_config, out / folder, progress=not quiet, quiet=quiet, backend=backend,
                       tensorboard=Path(tensorboard) / folder if tensorboard is not None else None)
    for i, (folder, spec) in enumerate(sweeps, 1):
        if not quiet:
            print(f"[search {i}/{len(sweeps)}] {spec['algo']} on {spec['env']} ({folder}): {len(spec['cells'])} "
                  f"cells x {spec['runs']} runs x {spec['episodes']} episodes", flush=True)
        # the search cell of the study's own step size is the study experiment (same config and run keys)
        made = sweep_mod.execute(spec, out / folder, progress=not quiet, quiet=quiet, backend=backend,
                                 adopt=[(out / f, c) for f, c, label in items if label is None])
        if not quiet:
            for cell, source in made["adopted"]:
                print(f"[search {i}/{len(sweeps)}] cell {cell} copied from {source}, not trained again", flush=True)
    record = None
    if faithfulness:
        if not quiet:
            print(f"[faithfulness] optimizers, update parity, {len(checked)} validation result(s)", flush=True)
        record = faithfulness_mod.write(faithfulness_mod.measure(checked), out)
    study_dirs = [out / f for f, _, label in items if label is None]
    ablation_dirs = [(label, out / f) for f, _, label in items if label is not None]
    md, html = write_report([*study_dirs, *(out / f for f, _ in sweeps)], out, ablation_dirs=ablation_dirs,
                            command=recorded_command(), budget=True, faithfulness=out / faithfulness_mod.FILE)
    return {"report_md": md, "report_html": html, "figures": out / "figures", "folders": [out / f for f, _, _ in items],
            "searches": [out / f for f, _ in sweeps], "faithfulness": record}

