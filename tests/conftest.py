"""Test-wide setup: the same host-device layout the CLI uses, before anything imports JAX; and the order
and grouping `python -m pytest -n 2` (pytest-xdist, `--dist loadgroup` in pyproject.toml) runs tests in."""

import gc

import pytest

from gymlab import _jax_setup

_jax_setup.configure()

import jax  # noqa: E402

_SHARED_SCOPES = ("module", "package")


def _shares_a_fixture(item: pytest.Item) -> bool:
    """Whether the test asks (directly or through its fixtures) for a module- or package-scoped fixture.
    Autouse fixtures do not count: the root one below is module-scoped for every module."""
    info = getattr(item, "_fixtureinfo", None)
    todo, seen = list(info.argnames if info else ()), set()
    while todo:
        name = todo.pop()
        if name in seen or name not in info.name2fixturedefs:
            continue
        seen.add(name)
        definition = info.name2fixturedefs[name][-1]
        if definition.scope in _SHARED_SCOPES:
            return True
        todo += definition.argnames
    return False


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Two rules for the 2-worker CI run (harmless without -n):
    - the tests of a module that share a module-scoped fixture (a trained folder) run on one worker
      (an `xdist_group` of the module), so the fixture is built once, not once per worker that runs one;
    - modules with a slow test run first (the order within a module kept), so the run does not end
      on one worker still in a long test while the other is idle. xdist hands out the largest groups
      first, then single tests in this order."""
    slow_modules = {item.module.__name__ for item in items if item.get_closest_marker("slow") and item.module}
    for item in items:
        if _shares_a_fixture(item):
            item.add_marker(pytest.mark.xdist_group(item.nodeid.split("::")[0]))
    order = {id(item): i for i, item in enumerate(items)}
    items.sort(key=lambda item: (getattr(item.module, "__name__", "") not in slow_modules, order[id(item)]))


@pytest.fixture(autouse=True, scope="module")
def _release_compiled_programs():
    """Drop JAX's compiled programs after each test module. Every cached executable keeps its LLVM code
    sections mapped; over a whole xdist worker they can exhaust the process's mappings, and then the
    next compile aborts the worker ("LLVM ERROR: Unable to allocate section memory", seen in CI) inside
    whichever test is compiling. Modules share no programs, and the persistent cache reloads any."""
    yield
    jax.clear_caches()
    gc.collect()
