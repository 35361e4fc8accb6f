"""The architecture's arrows (docs/architecture.md), read from the imports of every module in src/gymlab.

envs <- agents <- experiments <- plots/report <- workflows <- cli: a layer imports only layers below it;
only cli imports typer; nothing imports cli; no module of agents imports one that imports it back.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "gymlab"

# Layer -> the gymlab layers it must not import (top-level modules like errors/_jax_setup are shared).
FORBIDDEN = {
    "envs": {"agents", "experiments", "plots", "report", "workflows", "cli"},
    "agents": {"experiments", "plots", "report", "workflows", "cli"},
    "experiments": {"plots", "report", "workflows", "cli"},
    "plots": {"agents", "workflows", "cli"},
    "report": {"agents", "workflows", "cli"},
    "workflows": {"cli"},
}


def module_name(path: Path) -> str:
    parts = path.relative_to(SRC.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports(path: Path) -> set[str]:
    """Every module `path` imports, anywhere in the file (function-level imports included)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = module_name(path) if path.name == "__init__.py" else module_name(path).rpartition(".")[0]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package.split(".")[: len(package.split(".")) - node.level + 1] + ([base] if base else []))
            found.add(base)
            found |= {f"{base}.{a.name}" for a in node.names}  # `from gymlab.agents import hostloop`
    return found


MODULES = {module_name(p): imports(p) for p in sorted(SRC.rglob("*.py"))}


def layer(name: str) -> str | None:
    parts = name.split(".")
    return parts[1] if len(parts) > 1 and parts[0] == "gymlab" else None


def test_the_source_tree_is_read():
    assert {"gymlab.cli", "gymlab.agents.host.trainers", "gymlab.workflows.reproduce"} <= MODULES.keys()


@pytest.mark.parametrize("lower", sorted(FORBIDDEN))
def test_no_arrow_points_up(lower):
    bad = sorted(f"{m} imports {i}" for m, found in MODULES.items() if layer(m) == lower
                 for i in found if layer(i) in FORBIDDEN[lower])
    assert not bad, bad


def test_only_cli_imports_typer_and_nothing_imports_cli():
    typer_users = sorted(m for m, found in MODULES.items() if any(i.split(".")[0] in ("typer", "click") for i in found))
    assert typer_users and all(layer(m) == "cli" for m in typer_users), typer_users
    cli_users = sorted(m for m, found in MODULES.items() if layer(m) != "cli" and any(layer(i) == "cli" for i in found))
    assert not cli_users, cli_users


def test_agents_modules_import_no_circle():
    agents = {m: {i for i in found if i in MODULES and layer(i) == "agents" and i != "gymlab.agents"}
              for m, found in MODULES.items() if layer(m) == "agents"}

    def reaches(start: str, goal: str, seen: set[str]) -> bool:
        return any(n == goal or (n not in seen and reaches(n, goal, seen | {n})) for n in agents.get(start, ()))

    circles = sorted(m for m in agents if reaches(m, m, {m}))
    assert not circles, circles
    assert "gymlab.agents.host.trainers" not in agents["gymlab.agents.core.trainer"]
