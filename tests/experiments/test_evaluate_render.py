"""evaluate, render and the load API on a real trained REINFORCE folder; damaged files are one-line errors."""

from __future__ import annotations

import importlib.util
import json
import shutil

import numpy as np
import pandas as pd
import pytest

from gymlab.evaluation.evaluate import evaluate
from gymlab.store import results

pytestmark = pytest.mark.slow  # a module-wide fixture trains for many seconds

COLUMNS = ["run", "episode", "length", "return", "cum_steps", "loss", "value_mean", "finite"]
HAS_RENDER = all(importlib.util.find_spec(m) for m in ("imageio", "pygame"))


def test_parquet_loads_in_pandas_with_the_documented_columns(trained_dir):
    frame = pd.read_parquet(trained_dir / "records.parquet")
    assert list(frame.columns) == COLUMNS and len(frame) == 12
    assert frame["finite"].all() and (frame["length"] >= 1).all()
    assert results.load(trained_dir).records.equals(frame)
    assert set(results.load_params(trained_dir, 0)) == {"policy", "value"}


def test_evaluate_is_greedy_and_reproducible(trained_dir):
    table = evaluate(trained_dir, episodes=7, seed=3)
    assert list(table["run"]) == [0, 1]
    assert ((table["min_length"] >= 1) & (table["max_length"] <= 200)).all()
    np.testing.assert_array_equal(table["mean_length"], table["mean_return"])  # CartPole: reward 1 a step
    pd.testing.assert_frame_equal(table, evaluate(trained_dir, episodes=7, seed=3))


def test_evaluate_command_table_and_json(cli, trained_dir):
    code, out, err = cli(["evaluate", trained_dir, "--episodes", "5"])
    assert code == 0, err
    assert "mean length" in out and "mean" in out.splitlines()[-2]
    code, out, _ = cli(["evaluate", trained_dir, "--episodes", "5", "--json"])
    report = json.loads(out)
    assert code == 0 and len(report["runs"]) == 2 and report["mean"]["runs"] == 2


@pytest.mark.skipif(not HAS_RENDER, reason='render extra missing: pip install "gymlab[render]"')
def test_render_writes_a_gif_of_the_episode(cli, trained_dir, tmp_path):
    import imageio.v3 as iio

    code, out, err = cli(["render", trained_dir, "--run", "1", "--out", tmp_path / "run1.gif"])
    assert code == 0, err
    frames = iio.imread(tmp_path / "run1.gif", index=None)
    assert frames.ndim == 4 and frames.shape[1:] == (400, 600, 3) and len(frames) >= 2


@pytest.mark.skipif(not HAS_RENDER, reason='render extra missing: pip install "gymlab[render]"')
@pytest.mark.filterwarnings("ignore:os.fork:RuntimeWarning")  # reading it back starts ffmpeg under JAX
def test_render_writes_an_mp4_that_reads_back(cli, trained_dir, tmp_path):
    import imageio.v3 as iio

    mp4 = tmp_path / "run1.mp4"
    code, out, err = cli(["render", trained_dir, "--run", "1", "--out", mp4, "--fps", "25", "--json"])
    assert code == 0 and err == "", err
    frames = iio.imread(mp4, index=None, plugin="FFMPEG")
    assert frames.shape == (json.loads(out)["frames"], 400, 600, 3)  # every frame, at its own size
    assert frames.std() > 0  # a picture, not a blank
    meta = iio.immeta(mp4, plugin="FFMPEG")
    assert meta["codec"] == "h264" and meta["fps"] == 25
    assert [p.name for p in tmp_path.iterdir()] == ["run1.mp4"]  # no temporary file left


def test_render_errors(cli, trained_dir, tmp_path, monkeypatch):
    code, _, err = cli(["render", trained_dir, "--out", tmp_path / "x.avi"])
    assert code == 2 and "must end in .gif or .mp4" in err
    code, _, err = cli(["render", trained_dir, "--run", "9", "--out", tmp_path / "x.gif"])
    assert code == 2 and "run must be in [0, 1]" in err
    import sys

    monkeypatch.setitem(sys.modules, "pygame", None)  # as if the render extra were not installed
    code, _, err = cli(["render", trained_dir, "--out", tmp_path / "x.gif"])
    assert code == 2 and 'pip install "gymlab[render]"' in err and err.count("\n") == 1
    assert not list(tmp_path.iterdir())


@pytest.mark.skipif(not HAS_RENDER, reason='render extra missing: pip install "gymlab[render]"')
def test_mp4_without_its_writer_is_one_line_and_the_gif_still_works(cli, trained_dir, tmp_path, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # imageio installed without MP4's writer
    code, _, err = cli(["render", trained_dir, "--out", tmp_path / "x.mp4"])
    assert code == 2 and "writing .mp4 needs imageio-ffmpeg" in err and err.count("\n") == 1
    assert cli(["render", trained_dir, "--out", tmp_path / "x.gif", "--quiet"])[0] == 0
    assert [p.name for p in tmp_path.iterdir()] == ["x.gif"]


@pytest.mark.parametrize("damaged", ["records.parquet", "params/run_001.safetensors"])
@pytest.mark.parametrize("command", ["evaluate", "render"])
def test_a_damaged_file_is_a_one_line_error(cli, trained_dir, tmp_path, damaged, command):
    folder = tmp_path / "copy"
    shutil.copytree(trained_dir, folder)
    data = (folder / damaged).read_bytes()
    (folder / damaged).write_bytes(data[: len(data) // 2])  # truncated, as by a full disk
    args = ["evaluate", folder] if command == "evaluate" else ["render", folder, "--run", "1",
                                                                 "--out", tmp_path / "v.gif"]
    code, _, err = cli(args)
    assert code == 2 and err.startswith("error: cannot read") and damaged.split("/")[-1] in err
    assert err.count("\n") == 1 and "Traceback" not in err


def test_dqn_records_have_epsilon_and_evaluate(cli, tmp_path):
    out = tmp_path / "dqn"
    code, _, err = cli(["train", "dqn", "CartPole-v0", "--runs", "2", "--episodes", "3", "--set", "batch_size=8",
                        "--set", "memory_size=32", "--quiet", "--out", out])
    assert code == 0, err
    frame = pd.read_parquet(out / "records.parquet")
    assert list(frame.columns) == [*COLUMNS, "epsilon"]
    assert ((frame["epsilon"] > 0) & (frame["epsilon"] <= 0.9)).all()
    assert set(results.load_params(out, 1)) == {"q"}
    assert len(evaluate(out, episodes=2)) == 2
