"""The top-level Python API: lazy `import gymlab`, train/load with Python values, Results' curves, plot
and evaluate, and bad input as one GymlabError carrying the CLI's message."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from exp_helpers import assert_events_match_records, assert_same_results
from matplotlib.figure import Figure

import gymlab
from gymlab.configs.experiment import resolve_config
from gymlab.evaluation import evaluate
from gymlab.store import results

pytestmark = pytest.mark.slow  # a module-wide fixture trains for many seconds

TINY = {"runs": 2, "episodes": 6, "chunk_episodes": 3, "quiet": True}


@pytest.fixture(scope="module")
def study_and_tuned(tmp_path_factory):
    """gymlab.train results of REINFORCE on CartPole-v0, presets study and tuned, 2 runs x 6 episodes."""
    root = tmp_path_factory.mktemp("api")
    return [gymlab.train("reinforce", "CartPole-v0", preset=p, out=root / p, **TINY) for p in ("study", "tuned")]


def test_import_gymlab_is_light_and_the_api_is_at_the_top(trained_api_folder):
    code = ("import sys, gymlab; assert 'jax' not in sys.modules and 'pandas' not in sys.modules; "
            "assert {'train', 'sweep', 'load', 'reproduce', 'Results', 'Sweep', 'GymlabError'} <= set(dir(gymlab)); "
            f"res = gymlab.load({str(trained_api_folder)!r}); assert 'jax' not in sys.modules, 'load imported JAX'; "
            "assert isinstance(res, gymlab.Results) and issubclass(gymlab.GymlabError, Exception); "
            "print(len(res.records))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "12"
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        gymlab.nope  # noqa: B018


@pytest.fixture(scope="module")
def trained_api_folder(study_and_tuned):
    return study_and_tuned[0].path


def test_train_takes_python_values_and_equals_the_cli(tmp_path, cli_main):
    res = gymlab.train("reinforce", "CartPole-v0", out=tmp_path / "api", lr_policy=np.float32(2e-3),
                       hidden=(16, 8), discount_policy_gradient=False, **TINY)
    assert res.config == resolve_config("reinforce", "CartPole-v0", overrides=[
        ("lr_policy", str(float(np.float32(2e-3)))), ("hidden", "16,8"), ("discount_policy_gradient", "false"),
        ("runs", "2"), ("episodes", "6"), ("chunk_episodes", "3")]).to_dict()
    code, _, err = cli_main(["train", "reinforce", "CartPole-v0", "--runs", "2", "--episodes", "6", "--quiet",
                             "--set", f"lr_policy={float(np.float32(2e-3))}", "--set", "hidden=16,8",
                             "--set", "discount_policy_gradient=false", "--set", "chunk_episodes=3",
                             "--out", tmp_path / "cli"])
    assert code == 0, err
    assert_same_results(res.path, tmp_path / "cli")
    again = gymlab.load(tmp_path / "cli")
    assert isinstance(again, gymlab.Results) and again.summary == results.load(tmp_path / "cli").summary


def test_out_none_makes_a_new_timestamped_folder_under_runs(study_and_tuned, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    first = gymlab.train("reinforce", "CartPole-v0", **TINY)
    second = gymlab.train("reinforce", "CartPole-v0", **TINY)
    assert first.path.parent == second.path.parent == gymlab.workflows.api.DEFAULT_ROOT
    assert first.path != second.path and first.path.name.startswith("reinforce-CartPole-v0-20")
    pd.testing.assert_frame_equal(first.records, second.records)
    pd.testing.assert_frame_equal(first.records, study_and_tuned[0].records)


@pytest.mark.parametrize("call, args", [
    (dict(algo="sac"), ["sac", "CartPole-v0"]),
    (dict(env="CartPole-v9"), ["reinforce", "CartPole-v9"]),
    (dict(preset="fast"), ["reinforce", "CartPole-v0", "--preset", "fast"]),
    (dict(lr_polcy=1e-3), ["reinforce", "CartPole-v0", "--set", "lr_polcy=1e-3"]),
    (dict(lr_policy=-1.0), ["reinforce", "CartPole-v0", "--set", "lr_policy=-1.0"]),
    (dict(hidden="wide"), ["reinforce", "CartPole-v0", "--set", "hidden=wide"]),
    (dict(runs=0), ["reinforce", "CartPole-v0", "--runs", "0"]),
], ids=["algo", "env", "preset", "key", "value", "hidden", "runs"])
def test_bad_input_is_one_gymlab_error_with_the_cli_message(tmp_path, cli_main, call, args):
    kwargs = {"algo": "reinforce", "env": "CartPole-v0", **call}
    with pytest.raises(gymlab.GymlabError) as info:
        gymlab.train(kwargs.pop("algo"), kwargs.pop("env"), out=tmp_path / "api", quiet=True, **kwargs)
    code, _, err = cli_main(["train", *args, "--out", tmp_path / "cli", "--quiet"])
    assert code == 2 and err == f"error: {info.value}\n"
    assert not (tmp_path / "api").exists()


def test_a_folder_of_another_experiment_is_the_same_error(study_and_tuned, cli_main):
    folder = study_and_tuned[0].path
    with pytest.raises(gymlab.GymlabError, match="holds a different experiment") as info:
        gymlab.train("reinforce", "CartPole-v0", out=folder, **(TINY | {"runs": 3}))
    code, _, err = cli_main(["train", "reinforce", "CartPole-v0", "--runs", "3", "--episodes", "6", "--set",
                             "chunk_episodes=3", "--out", folder, "--quiet"])
    assert code == 2 and err == f"error: {info.value}\n"
    with pytest.raises(gymlab.GymlabError, match="no results folder"):
        gymlab.load(folder.parent / "missing")


def test_curves_are_the_per_episode_statistics_over_runs(study_and_tuned):
    res = study_and_tuned[0]
    curves = res.curves()
    wide = res.records.pivot(index="episode", columns="run", values="length").to_numpy(np.float64)
    assert list(curves.index) == list(range(6))
    np.testing.assert_allclose(curves["length_mean"], wide.mean(axis=1), rtol=0, atol=1e-12)
    np.testing.assert_allclose(curves["length_std"], wide.std(axis=1, ddof=1), rtol=0, atol=1e-12)
    returns = res.records.pivot(index="episode", columns="run", values="return").to_numpy(np.float64)
    np.testing.assert_allclose(curves["return_mean"], returns.mean(axis=1), rtol=1e-6)
    assert (curves["length_count"] == 2).all() and (curves["return_count"] == 2).all()


def test_plot_returns_the_figure_and_overlays_presets(study_and_tuned):
    study, tuned = study_and_tuned
    fig = study.plot()
    assert isinstance(fig, Figure) and len(fig.axes) == 2
    assert [t.get_text() for t in fig.axes[1].get_legend().get_texts()][0].startswith("REINFORCE (2 runs)")
    both = study.plot(tuned, band="se", title="two presets")
    legend = [t.get_text() for t in both.axes[1].get_legend().get_texts()]
    assert legend[0].startswith("REINFORCE study") and legend[1].startswith("REINFORCE tuned")
    assert both.axes[0].get_title() == "two presets"
    with pytest.raises(gymlab.GymlabError, match="band must be one of std, se, ci"):
        study.plot(band="iqr")
    with pytest.raises(gymlab.GymlabError, match="labels: 1 given for 2 results"):
        study.plot(tuned, labels=["one"])


def test_plot_saves_the_figure_in_the_folder_as_gymlab_plot_draws_it(study_and_tuned, cli_main, tmp_path):
    study, tuned = study_and_tuned
    fig = study.plot()
    stem = f"curves_reinforce_CartPole-v0_{study.path.name}"
    code, _, err = cli_main(["plot", study.path, "--out", tmp_path / "cli", "--quiet"])
    assert code == 0, err
    assert sorted(p.name for p in (tmp_path / "cli").iterdir()) == [f"{stem}.pdf", f"{stem}.png"]
    saved = study.path / "figures" / stem
    assert saved.with_suffix(".png").read_bytes() == (tmp_path / "cli" / f"{stem}.png").read_bytes()
    assert saved.with_suffix(".pdf").read_bytes().startswith(b"%PDF")
    assert fig.axes[0].get_title() == f"REINFORCE on CartPole-v0 ({study.path.name})"
    study.plot(tuned, out=tmp_path / "mine", title="two presets")
    overlay = "curves_reinforce_CartPole-v0_study_vs_tuned"
    assert sorted(p.name for p in (tmp_path / "mine").iterdir()) == [f"{overlay}.pdf", f"{overlay}.png"]
    assert gymlab.train("reinforce", "CartPole-v0", out=study.path, **TINY).records.equals(study.records)
    (tmp_path / "a-file").write_text("")
    with pytest.raises(gymlab.GymlabError, match="a-file: not a folder"):
        study.plot(out=tmp_path / "a-file")


def test_evaluate_wraps_the_greedy_evaluation(study_and_tuned):
    res = study_and_tuned[0]
    table = res.evaluate(episodes=3, seed=1)
    pd.testing.assert_frame_equal(table, evaluate.evaluate(res.path, episodes=3, seed=1))
    assert list(table["run"]) == [0, 1]
    with pytest.raises(gymlab.GymlabError, match="episodes must be >= 1, got 0"):
        res.evaluate(episodes=0)


def test_train_writes_tensorboard_and_continues_a_finished_folder(study_and_tuned, tmp_path):
    out, tb = tmp_path / "exp", tmp_path / "tb"
    gymlab.train("reinforce", "CartPole-v0", out=out, tensorboard=tb, **(TINY | {"episodes": 4}))
    res = gymlab.train("reinforce", "CartPole-v0", out=out, tensorboard=tb, **TINY)
    assert_same_results(out, study_and_tuned[0].path)
    assert_events_match_records(tb, res.records)


SWEEP = {"runs": 2, "episodes": 3, "chunk_episodes": 3, "hidden": (16,), "quiet": True}
SWEEP_CLI = ["--runs", "2", "--episodes", "3", "--set", "chunk_episodes=3", "--set", "hidden=16", "--quiet"]


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    """gymlab.sweep of REINFORCE on CartPole-v0: a tied 2-value grid, 2 runs x 3 episodes, both cells confirmed."""
    out = tmp_path_factory.mktemp("api-sweep") / "sweep"
    return gymlab.sweep("reinforce", "CartPole-v0", out, grid={("lr_policy", "lr_value"): [1e-3, np.float64(2e-3)]},
                        confirm=2, **SWEEP)


def test_sweep_takes_python_values_and_equals_the_cli(swept, tmp_path, cli_main):
    assert isinstance(swept, gymlab.Sweep) and gymlab.sweep is gymlab.workflows.api.sweep
    assert swept.cells == ["lr_policy=lr_value=0.001", "lr_policy=lr_value=0.002"]
    assert swept.best == swept.ranking["confirm"]["confirmed_best"] and swept.best in swept.cells
    assert set(swept.rows["phase"]) == {"search", "confirm"} and len(swept.rows) == 2 * 2 * 2
    code, out, err = cli_main(["sweep", "reinforce", "CartPole-v0", "--grid", "lr_policy,lr_value=1e-3,2e-3",
                               "--confirm", "2", *SWEEP_CLI, "--json", "--out", tmp_path / "cli"])
    assert code == 0, err
    assert json.loads(out) == json.loads((swept.path / "ranking.json").read_text())
    for name in swept.cells:
        assert_same_results(swept.path / "cells" / name, tmp_path / "cli" / "cells" / name)


def test_a_sweep_cell_is_a_results_and_a_rerun_trains_nothing(swept, monkeypatch):
    best, other = swept.cell(), swept.cell(swept.cells[1])
    assert isinstance(best, gymlab.Results) and best.path == swept.path / "cells" / swept.best
    assert other.config["agent"]["lr_policy"] == other.config["agent"]["lr_value"] == 2e-3
    assert swept.cell(swept.best, confirm=True).path == swept.path / "confirm" / swept.best
    with pytest.raises(gymlab.GymlabError, match="no search cell 'lr=1' in .*; known: lr_policy=lr_value=0.001"):
        swept.cell("lr=1")
    from gymlab.configs import algorithms

    monkeypatch.setattr(algorithms, "batched", lambda t: pytest.fail("trained again"))
    again = gymlab.sweep("reinforce", "CartPole-v0", swept.path, grid={"lr_policy,lr_value": [1e-3, 2e-3]},
                         confirm=2, **SWEEP)
    assert again.ranking == swept.ranking and again.rows.equals(swept.rows)


def test_a_sweep_parquet_damaged_inside_is_refused_in_one_line(swept, tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    from gymlab.store.sweep_folder import load_sweep

    folder = shutil.copytree(swept.path, tmp_path / "sweep")
    rows = folder / "sweep.parquet"
    assert b"content_sha256" in pq.read_schema(rows).metadata
    by = ["phase", "cell", "run"]  # what the sweep wrote matches its checksum and reads back (sorted)
    assert load_sweep(folder).rows.equals(swept.rows.sort_values(by, kind="stable").reset_index(drop=True))
    table = pq.read_table(rows)
    runs = table.column("run").to_numpy().copy()
    runs[len(runs) // 2] += 1  # well-formed, its schema metadata (the old checksum) kept
    table = table.set_column(table.column_names.index("run"), "run", pa.array(runs))
    pq.write_table(table.replace_schema_metadata(pq.read_schema(rows).metadata), rows)
    with pytest.raises(gymlab.GymlabError, match=r"sweep\.parquet is damaged") as info:
        load_sweep(folder)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("call, args", [
    (dict(grid={"lr_polcy": [1e-3]}), ["--grid", "lr_polcy=1e-3"]),
    (dict(grid={"lr_policy": [-1e-3, 1e-3]}), ["--grid", "lr_policy=-1e-3,1e-3"]),
    (dict(grid={"hidden": [(16, 16), "wide"]}), ["--grid", "hidden=16x16,wide"]),
    (dict(), []),
    (dict(random=3, space={"hidden": ("log", 16, 128)}), ["--random", "3", "--space", "hidden=log:16:128"]),
    (dict(random=3, space={"lr_policy": ("normal", 0, 1)}), ["--random", "3", "--space", "lr_policy=normal:0:1"]),
    (dict(grid={"lr_policy": [1e-3, 2e-3]}, confirm=3), ["--grid", "lr_policy=1e-3,2e-3", "--confirm", "3"]),
    (dict(grid={"lr_policy": [1e-3]}, lr_policy=1e-4), ["--grid", "lr_policy=1e-3", "--set", "lr_policy=1e-4"]),
    (dict(grid={"lr_policy": [1e-3]}, preset="fast"), ["--grid", "lr_policy=1e-3", "--preset", "fast"]),
    (dict(grid={"lr_policy": [1e-3]}, backend="slurm"), ["--grid", "lr_policy=1e-3", "--backend", "slurm"]),
], ids=["key", "value", "tuple", "nothing", "structural", "distribution", "confirm", "set-and-swept", "preset",
        "backend"])
def test_bad_sweep_input_is_one_gymlab_error_with_the_cli_message(tmp_path, cli_main, call, args):
    with pytest.raises(gymlab.GymlabError) as info:
        gymlab.sweep("reinforce", "CartPole-v0", tmp_path / "api", **(SWEEP | call))
    code, _, err = cli_main(["sweep", "reinforce", "CartPole-v0", *args, *SWEEP_CLI, "--out", tmp_path / "cli"])
    assert code == 2 and err == f"error: {info.value}\n"
    assert not (tmp_path / "api").exists() and not (tmp_path / "cli").exists()


@pytest.mark.parametrize("call, says", [
    (dict(grid={"lr_policy": 1e-3}), "grid lr_policy: expects a list of values, got 0.001"),
    (dict(grid={"lr_policy": [1e-3]}, random=-1), "random must be a whole number >= 0, got -1"),
    (dict(grid={"lr_policy": [1e-3]}, confirm="2"), "confirm must be a whole number >= 0, got '2'"),
    (dict(random=2, space={"lr_policy": 5}), "space lr_policy: expects 'log:LO:HI'"),
    (dict(grid={"lr_policy": [1e-3]}, runs=0), "runs must be >= 1"),
])
def test_bad_python_values_of_a_sweep_are_gymlab_errors(tmp_path, call, says):
    with pytest.raises(gymlab.GymlabError, match=re.escape(says)):
        gymlab.sweep("reinforce", "CartPole-v0", tmp_path / "api", **(SWEEP | call))
    assert not (tmp_path / "api").exists()


def test_a_space_of_tuples_is_the_cli_text():
    from gymlab.workflows.api import _sweep_space

    assert _sweep_space({"lr": ("log", 1e-4, 1e-2), "hidden": ("choice", (64, 64), (128,)), "double_q": "choice:true",
                         "gamma": ("choice", [0.99, np.float32(1.0)]), "x": ("choice", True, False)}) == {
        "lr": "log:0.0001:0.01", "hidden": "choice:64x64,128", "double_q": "choice:true",
        "gamma": "choice:0.99,1.0", "x": "choice:true,false"}
