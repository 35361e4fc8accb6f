"""The generated reference pages (run by mkdocs-gen-files at every `mkdocs build`, so they cannot drift):
the CLI from the commands themselves, every config field from the config classes, the presets from the
preset table, and a check that every public name of the API reference has a docstring.

A failed check raises, and the build fails with it (`mkdocs build --strict` in `.ci/run`).
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import json

import mkdocs_gen_files
import typer

from gymlab import agents
from gymlab.agents.core import fields
from gymlab.cli import app
from gymlab.configs import presets
from gymlab.configs.experiment import EXPERIMENT_DEFAULTS, EXPERIMENT_HELP, EXPERIMENT_MINIMA

# The modules whose public names docs/reference/python-api.md documents (mkdocstrings renders them).
API_MODULES = ("gymlab.workflows.api", "gymlab.errors", "gymlab.envs.registry", "gymlab.store.results")

# What every command shares, said once above the generated sections.
CLI_CONVENTIONS = """\
* **Resume.** Training is saved after every chunk of episodes (atomically). Re-run the same command on the
  same `--out` after a crash, `kill -9` or Ctrl-C and it continues where it stopped; the records and
  parameters are bit-identical to an uninterrupted run. A folder made by another config is refused.
* **Bad input** (unknown algorithm/environment/preset, a mistyped key — the near match is suggested —, a
  negative learning rate, an infinite or NaN value, a seed beyond 2**63 - 1, malformed YAML, a damaged
  results folder, a config whose estimated memory exceeds what the machine has available) gives one line
  `error: ...` and exit status 2; nothing already written is touched.
* `train` ends with the result: converged length mean ± std, its CI, runs solved, episodes to solve.
* **Common options.** Every command takes `--json`: one JSON value on stdout describing what it made
  (train: the folder, its metadata and summary; sweep: ranking.json; plot/report/export/render/reproduce:
  the files written; presets: the presets as data), nothing else on stdout. Every command but `presets`
  takes `--quiet/-q`: no progress bars or status lines, and the commands that make files (train, render,
  reproduce, plot, report, export, faithfulness) print nothing; evaluate, sweep and validate still print
  their table or verdict. `gymlab --help` and `gymlab presets` start in about 0.2 s
  (`python bench/cli_startup.py`).
* **Numerics.** The commands that train or evaluate take `--numerics portable|fast`: portable (the
  default) gives the same bits on any x86-64 CPU and core count, fast leaves XLA its defaults for this
  CPU; metadata.json records it and a resume keeps it (Explanation: Determinism).
  `gymlab fingerprint` says whether this machine gives the release's published digits.
"""


def _cli_page() -> str:
    root = typer.main.get_command(app)
    root_ctx = root.context_class(root, info_name="gymlab", max_content_width=100, terminal_width=100)
    lines = ["# Command line", "",
             "Generated from the commands themselves at every build of this site (`docs/_scripts/gen_reference.py`):",
             "each section is the command's `--help`.", "", "## What every command shares", "", CLI_CONVENTIONS, "",
             "## gymlab", "",
             "```text", root.get_help(root_ctx), "```", ""]
    for name, cmd in root.commands.items():
        ctx = cmd.context_class(cmd, info_name=name, parent=root_ctx, max_content_width=100, terminal_width=100)
        lines += [f"## gymlab {name}", "", "```text", cmd.get_help(ctx), "```", ""]
    return "\n".join(lines)


def _cell(value: object) -> str:
    text = json.dumps(list(value) if isinstance(value, tuple) else value)
    return f"`{text}`".replace("|", "\\|")


def _config_page() -> str:
    lines = ["# Config fields", "",
             "Generated from the config classes at every build (`docs/_scripts/gen_reference.py`). "
             "A **static** field fixes the compiled program (structure: cells differing in it are separate "
             "compile groups); a **traced** one is data, a float carried in `carry[\"hp\"]` and batched over "
             "runs and sweep cells (one program for all its values). Set any of them with `--set KEY=VALUE`, "
             "a `--config` YAML file, or a keyword of `gymlab.train`.", "",
             "## Experiment", "",
             "| key | default | minimum | what it is |", "|---|---|---|---|"]
    for key, default in EXPERIMENT_DEFAULTS.items():
        lines.append(f"| `{key}` | {_cell(default)} | {EXPERIMENT_MINIMA[key]} | {EXPERIMENT_HELP[key]} |")
    for algo in agents.ALGORITHMS:
        config_cls = agents.get(algo).Config
        rows = [row for row in presets.list_presets() if row["algo"] == algo]
        names = list(dict.fromkeys(row["preset"] for row in rows))  # study if it has one (PPO: cleanrl)
        shown = presets.DEFAULT_PRESET if presets.DEFAULT_PRESET in names else names[0]
        study = {row["env"]: row for row in rows if row["preset"] == shown}
        lines += ["", f"## {algo}", "", inspect.getdoc(config_cls) or "", "",
                  f"| field | kind | default | what it is | `{shown}` preset: value and source |",
                  "|---|---|---|---|---|"]
        for f in dataclasses.fields(config_cls):
            kind = "traced" if f.name in fields.traced_fields(config_cls) else "static"
            study_cells = "<br>".join(
                f"{env}: {_cell(row['values'][f.name])}, {row['sources'][f.name]}" for env, row in study.items())
            lines.append(f"| `{f.name}` | {kind} | {_cell(f.default)} | {f.metadata['help']} | {study_cells} |")
    return "\n".join(lines) + "\n"


def _presets_page() -> str:
    lines = ["# Presets", "",
             "Generated from `gymlab.configs.presets` at every build; `gymlab presets` lists them, "
             "`gymlab presets --full` prints the same (`--json` as data). `study` is the study's settings, "
             "exactly; `tuned` what gymlab's own searches chose ([the evidence](../tuning.md)); `zoo` "
             "rl-baselines3-zoo's values.", ""]
    for row in presets.list_presets():
        lines += [f"## {row['algo']} {row['env']} `{row['preset']}`", "", f"{row['purpose']}.", "",
                  "| key | value | source |", "|---|---|---|"]
        for key, value in row["experiment"].items():
            lines.append(f"| `{key}` | {_cell(value)} | {row['experiment_sources'][key]} |")
        for key, value in row["values"].items():
            lines.append(f"| `{key}` | {_cell(value)} | {row['sources'][key]} |")
        lines.append("")
    return "\n".join(lines)


def undocumented(module_names: tuple[str, ...] = API_MODULES) -> list[str]:
    """Public functions, classes and their public methods in `module_names` without a docstring."""
    missing = []
    for module_name in module_names:
        module = importlib.import_module(module_name)
        for name, obj in vars(module).items():
            if name.startswith("_") or getattr(obj, "__module__", None) != module_name:
                continue
            if not (inspect.isfunction(obj) or inspect.isclass(obj)):
                continue
            if not inspect.getdoc(obj):
                missing.append(f"{module_name}.{name}")
            if inspect.isclass(obj):
                for attr, member in vars(obj).items():
                    target = member.fget if isinstance(member, property) else member
                    if not attr.startswith("_") and inspect.isfunction(target) and not target.__doc__:
                        missing.append(f"{module_name}.{name}.{attr}")
    return missing


def main() -> None:
    missing = undocumented()
    if missing:
        raise SystemExit(f"the API reference has undocumented public names: {', '.join(missing)}")
    for path, text in (("reference/cli.md", _cli_page()), ("reference/config.md", _config_page()),
                       ("reference/presets.md", _presets_page())):
        with mkdocs_gen_files.open(path, "w") as out:
            out.write(text)


if __name__ in ("__main__", "<run_path>"):  # mkdocs-gen-files runs it with runpy.run_path
    main()
