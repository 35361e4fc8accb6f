"""The results-folder and sweep-folder pages name every file and column a real experiment and sweep write."""

from __future__ import annotations

import re
from pathlib import Path

import doc_examples
import pandas as pd
import pytest

import gymlab

REFERENCE = doc_examples.DOCS / "reference"


def _named(page: str) -> set[str]:
    """Every `code` span of a page's tables (file names, columns, keys)."""
    text = (REFERENCE / page).read_text()
    return {m for line in text.splitlines() if line.startswith("|") for m in re.findall(r"`([^`]+)`", line)}


def _files(folder: Path) -> set[str]:
    return {p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file()}


@pytest.mark.slow
def test_the_results_folder_page_names_every_file_and_column(tmp_path):
    res = gymlab.train("dqn", "CartPole-v0", runs=2, episodes=3, out=tmp_path / "exp", quiet=True)
    named = _named("results-folder.md")
    files = {re.sub(r"run_\d+", "run_000", f) for f in _files(res.path)}
    assert files and files <= named, files - named
    assert set(pd.read_parquet(res.path / "records.parquet").columns) <= named
    assert {"checkpoint/state.safetensors", ".gymlab.lock"} <= named  # while training: named too


@pytest.mark.slow
def test_the_sweep_folder_page_names_every_file_and_column(tmp_path):
    sw = gymlab.sweep("reinforce", "CartPole-v0", tmp_path / "sw", grid={"lr_policy": [1e-3, 2e-3]}, runs=2,
                      episodes=9, confirm=1, halving=3, rungs=2, chunk_episodes=3, quiet=True)
    named = _named("sweep-folder.md")
    tops = {f.split("/")[0] for f in _files(sw.path)}
    patterns = {"cells": "cells/<name>/", "confirm": "confirm/<name>/", "groups": "groups/<phase>-g<i>/"}
    assert {patterns.get(t, t) for t in tops} <= named, tops
    columns = set(pd.read_parquet(sw.path / "sweep.parquet").columns) - {"lr_policy"}  # the swept key's column
    assert columns <= named | {"one column per swept key"}, columns - named
    for key in sw.spec:
        assert f"`{key}`" in (REFERENCE / "sweep-folder.md").read_text(), key
