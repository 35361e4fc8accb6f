"""The workflows tests share the experiments tests' helpers (exp_helpers.py); the CLI run in-process."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent.parent / "experiments"))


@pytest.fixture
def cli_main(capsys):
    """run(args) -> (exit code, stdout, stderr) of `gymlab args` in this process."""
    from gymlab.cli import main

    def run(args):
        capsys.readouterr()
        with pytest.raises(SystemExit) as exit_info:
            main([str(a) for a in args])
        out, err = capsys.readouterr()
        return exit_info.value.code or 0, out, err

    return run
