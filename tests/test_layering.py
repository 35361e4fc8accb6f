"""The architecture's arrows (docs/architecture.md), read from the imports of every module in src/gymlab.

Every package has a place in LAYERS; a module may import its own package and the packages below it, never
one above. The read side (plots, report) imports only store and stats (report also draws with plots). No
import cycle among all modules; only cli imports typer; no folder holds more than a fifth of the lines or
more than 16 modules.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "gymlab"

# Bottom to top. `errors`, `_jax_setup` and `record_schema` are shared by all; `reference` (PyTorch) stands alone.
LAYERS = ["envs", "agents", "store", "stats", "configs", "backends", "experiments", "sweeps", "evaluation",
          "faithfulness", "plots", "report", "workflows", "cli"]
SHARED = {"errors", "_jax_setup", "record_schema"}
# The packages each package may import besides the shared modules (and itself).
ALLOWED = {pkg: set(LAYERS[:i]) for i, pkg in enumerate(LAYERS)}
ALLOWED["plots"] = {"store", "stats"}
ALLOWED["report"] = {"store", "stats", "plots"}
ALLOWED["faithfulness"] |= {"reference"}
ALLOWED["reference"] = set()
ALLOWED["gymlab"] = {"envs"}  # the package's __init__ registers the Gymnasium envs


def module_name(path: Path) -> str:
    parts = path.relative_to(SRC.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULE_NAMES = {module_name(p) for p in SRC.rglob("*.py")}


def imports(path: Path) -> set[str]:
    """The modules `path` imports, anywhere in the file (function-level imports included): for
    `from a.b import c`, a.b.c if that is a module, else a.b."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = module_name(path) if path.name == "__init__.py" else module_name(path).rpartition(".")[0]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package.split(".")[: len(package.split(".")) - node.level + 1]
                                + ([base] if base else []))
            for a in node.names:
                found.add(f"{base}.{a.name}" if f"{base}.{a.name}" in MODULE_NAMES else base)
    return found


MODULES = {module_name(p): imports(p) for p in sorted(SRC.rglob("*.py"))}


def package(name: str) -> str | None:
    parts = name.split(".")
    if parts[0] != "gymlab":
        return None
    return parts[1] if len(parts) > 1 else "gymlab"


def test_the_source_tree_is_read():
    assert {"gymlab.cli", "gymlab.agents.dqn.loop", "gymlab.workflows.reproduce",
            "gymlab.store.results"} <= MODULES.keys()


def test_every_package_has_a_place():
    packages = {package(m) for m in MODULES} - SHARED - {"gymlab"}
    assert packages <= set(ALLOWED), sorted(packages - set(ALLOWED))


@pytest.mark.parametrize("pkg", sorted(ALLOWED))
def test_no_arrow_points_up(pkg):
    allowed = ALLOWED[pkg] | SHARED | {pkg}
    bad = sorted(f"{m} imports {i}" for m, found in MODULES.items() if package(m) == pkg
                 for i in found if package(i) is not None and package(i) not in allowed and i != "gymlab")
    assert not bad, bad


def test_no_import_cycle_among_all_modules():
    graph = {m: {i for i in found if i in MODULES and i != m} for m, found in MODULES.items()}
    state: dict[str, int] = {}
    cycles = []

    def visit(m: str, path: list[str]) -> None:
        state[m] = 1
        for n in sorted(graph[m]):
            if state.get(n) == 1:
                cycles.append(" -> ".join(path[path.index(n):] + [n]))
            elif n not in state:
                visit(n, path + [n])
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])
    assert not cycles, cycles


def test_only_cli_imports_typer_and_nothing_imports_cli():
    typer_users = sorted(m for m, found in MODULES.items() if any(i.split(".")[0] in ("typer", "click") for i in found))
    assert typer_users and all(package(m) == "cli" for m in typer_users), typer_users
    cli_users = sorted(m for m, found in MODULES.items()
                       if package(m) != "cli" and any(package(i) == "cli" for i in found))
    assert not cli_users, cli_users


def test_no_folder_holds_more_than_a_fifth_of_the_lines_or_16_modules():
    lines = {p: len(p.read_text(encoding="utf-8").splitlines()) for p in SRC.rglob("*.py")}
    total = sum(lines.values())
    folders: dict[Path, list[int]] = {}
    for p, n in lines.items():
        for folder in p.relative_to(SRC).parents:
            if folder != Path("."):
                folders.setdefault(folder, []).append(n)
    too_big = {str(f): sum(ns) for f, ns in folders.items() if sum(ns) > total / 5}
    assert not too_big, f"{too_big} of {total} lines"
    too_many = {str(f): len(list((SRC / f).glob("*.py"))) for f in folders if len(list((SRC / f).glob("*.py"))) > 16}
    assert not too_many, too_many


def test_the_shared_modules_import_only_each_other():
    bad = sorted(f"{m} imports {i}" for m, found in MODULES.items() if package(m) in SHARED
                 for i in found if package(i) is not None and package(i) not in SHARED)
    assert not bad, bad
