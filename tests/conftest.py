"""Test-wide setup: the same host-device layout the CLI uses, before anything imports JAX."""

import gc

import pytest

from gymlab import _jax_setup

_jax_setup.configure()

import jax  # noqa: E402


@pytest.fixture(autouse=True, scope="module")
def _release_compiled_programs():
    """Drop JAX's compiled programs after each test module. Every cached executable keeps its LLVM code
    sections mapped; over a whole xdist worker they can exhaust the process's mappings, and then the
    next compile aborts the worker ("LLVM ERROR: Unable to allocate section memory", seen in CI) inside
    whichever test is compiling. Modules share no programs, and the persistent cache reloads any."""
    yield
    jax.clear_caches()
    gc.collect()
