"""The top-level Python API: lazy `import gymlab`, train/load with Python values, Results' curves, plot
and evaluate, and bad input as one GymlabError carrying the CLI's message."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure

import gymlab
from gymlab.evaluation import evaluate
from gymlab.store import results
from gymlab.configs.experiment import resolve_config

from exp_helpers import assert_events_match_records, assert_same_results

TINY = {"runs": 2, "episodes": 6, "chunk_episodes": 3, "quiet": True}


@pytest.fixture(scope="module")
def study_and_tuned(tmp_path_factory):
    """gymlab.train results of REINFORCE on CartPole-v0, presets study and tuned, 2 runs x 6 episodes."""
    root = tmp_path_factory.mktemp("api")
    return [gymlab.train("reinforce", "CartPole-v0", preset=p, out=root / p, **TINY) for p in ("study", "tuned")]


def test_import_gymlab_is_light_and_the_api_is_at_the_top(trained_api_folder):
    code = ("import sys, gymlab; assert 'jax' not in sys.modules and 'pandas' not in sys.modules; "
            "assert {'train', 'load', 'reproduce', 'Results', 'GymlabError'} <= set(dir(gymlab)); "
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
        ("runs", "2"), ("episodes", "6"), ("chunk_episodes", "3")])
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
    (dict(algo="ppo"), ["ppo", "CartPole-v0"]),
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
