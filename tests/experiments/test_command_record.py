"""Every folder records the command that made it (metadata.json "command"), and the report's Reproduce
section shows it: the CLI's argv as typed, the Python API's call, a sweep's cells and a reproduction's."""

from __future__ import annotations

import json
import shlex

from test_cli import FAKE

import gymlab
from gymlab.report.build import details_section
from gymlab.store import results


def command_of(folder) -> str:
    return json.loads((folder / "metadata.json").read_text())["command"]


def test_train_records_its_command_as_typed_and_the_report_shows_it(cli, fake, tmp_path):
    args = [*FAKE, "--out", str(tmp_path / "exp"), "-q"]
    code, _, err = cli(args)
    assert code == 0, err
    assert command_of(tmp_path / "exp") == shlex.join(["gymlab", *args])
    reproduce = details_section([results.load(tmp_path / "exp")], None)[-1]
    assert reproduce.text == f"# exp\n{shlex.join(['gymlab', *args])}"


def test_the_python_api_records_its_call(fake, tmp_path):
    out = str(tmp_path / "api")
    gymlab.train("fake", "CartPole-v0", runs=2, episodes=4, out=out, quiet=True, chunk_episodes=2)
    assert command_of(tmp_path / "api") == (f"gymlab.train('fake', 'CartPole-v0', runs=2, episodes=4, out={out!r}, "
                                            "quiet=True, chunk_episodes=2)")


def test_a_sweeps_cells_record_the_sweep_command(cli, fake, tmp_path):
    args = ["sweep", "fake", "CartPole-v0", "--grid", "lr=0.5,0.25", "--runs", "2", "--episodes", "2",
            "--set", "chunk_episodes=2", "--out", str(tmp_path / "sw"), "-q"]
    code, _, err = cli(args)
    assert code == 0, err
    cells = sorted((tmp_path / "sw" / "cells").iterdir())
    assert len(cells) == 2 and {command_of(c) for c in cells} == {shlex.join(["gymlab", *args])}
