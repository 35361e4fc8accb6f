"""`plot` and `report` on a Typer app: good folders work, bad input is one line and exit status 2."""

from __future__ import annotations

import pytest
import typer
from typer.testing import CliRunner

from gymlab.cli.report import register


@pytest.fixture(scope="module")
def app():
    app = typer.Typer()
    register(app)
    return app


def invoke(app, *args):
    return CliRunner().invoke(app, [str(a) for a in args])


@pytest.mark.slow
@pytest.mark.parametrize("command", ["plot", "report"])
def test_good_folders(app, folders, tmp_path, command):
    dirs = [folders[("dqn", "Acrobot-v1")], folders[("reinforce", "Acrobot-v1")]]
    res = invoke(app, command, *dirs, "--out", tmp_path / "out", "--band", "se")
    assert res.exit_code == 0, res.output
    assert (tmp_path / "out" / ("report.html" if command == "report" else "compare_Acrobot-v1.png")).exists()


def _damage(kind: str, make_folder, tmp_path):
    """A folder broken in one way."""
    if kind == "missing":
        return tmp_path / "nowhere"
    if kind == "empty":
        (tmp_path / "empty").mkdir()
        return tmp_path / "empty"
    path = make_folder(tmp_path / kind, "dqn", "CartPole-v0", runs=2, episodes=10)
    if kind == "corrupt-parquet":
        (path / "records.parquet").write_bytes(b"PAR1 this is not a parquet file")
    elif kind == "truncated-parquet":
        data = (path / "records.parquet").read_bytes()
        (path / "records.parquet").write_bytes(data[: len(data) // 2])
    elif kind == "no-records":
        (path / "records.parquet").unlink()
    elif kind == "bad-yaml":
        (path / "config.yaml").write_text("env: [unclosed\n")
    elif kind == "unknown-env":
        (path / "config.yaml").write_text("algo: dqn\nenv: Pong-v5\n")
    return path


KINDS = ["missing", "empty", "corrupt-parquet", "truncated-parquet", "no-records", "bad-yaml", "unknown-env"]


@pytest.mark.parametrize("command", ["plot", "report"])
@pytest.mark.parametrize("kind", KINDS)
def test_bad_input_is_one_line_and_nonzero(app, make_folder, tmp_path, command, kind):
    bad = _damage(kind, make_folder, tmp_path)
    res = invoke(app, command, bad, "--out", tmp_path / "out")
    assert res.exit_code == 2
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and str(bad) in lines[0], res.output
    assert "Traceback" not in res.output


def test_a_bad_folder_among_good_ones_fails(app, folders, tmp_path):
    res = invoke(app, "report", folders[("dqn", "CartPole-v0")], tmp_path / "nowhere", "--out", tmp_path / "out")
    assert res.exit_code == 2 and res.output.startswith("error: ")


def test_bad_ablation_folder_fails(app, folders, tmp_path):
    res = invoke(app, "report", folders[("dqn", "CartPole-v0")], "--ablation", tmp_path / "nowhere",
                 "--out", tmp_path / "out")
    assert res.exit_code == 2 and "nowhere" in res.output


def test_unwritable_output_fails(app, folders, tmp_path):
    (tmp_path / "file").write_text("")
    res = invoke(app, "plot", folders[("dqn", "CartPole-v0")], "--out", tmp_path / "file" / "sub")
    assert res.exit_code == 2 and res.output.startswith("error: ")
