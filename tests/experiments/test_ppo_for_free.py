"""PPO gets every capability for free: it is one package (gymlab.agents.ppo) plus its registry entry, and
resume after kill -9, continuation, sweeps, Ray, TensorBoard, the Python API, evaluate and render work
for it unchanged, bit for bit where the DQN/REINFORCE tests ask for bits. One tiny PPO everywhere (2 envs
x 16 steps, 1 epoch of 2 minibatches, chunks of 2 episodes), so every test runs the same compiled chunk."""

from __future__ import annotations

import importlib.util
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from exp_helpers import assert_events_match_records, assert_same_results

from gymlab.configs.experiment import parse_set, resolve_config
from gymlab.experiments.runner import run_experiment
from gymlab.store import files, results

sys.path.insert(0, str(Path(__file__).parent.parent / "ray"))
from ray_helpers import CLI, env, netns_command, require_netns  # noqa: E402

pytestmark = pytest.mark.slow  # a module-wide fixture trains PPO

HERE = Path(__file__).parent
ENV = "CartPole-v1"
TINY = {"num_envs": 2, "num_steps": 16, "update_epochs": 1, "num_minibatches": 2, "chunk_episodes": 2}
SETS = [f"{k}={v}" for k, v in TINY.items()]
RUNS, EPISODES = 2, 6
ARGS = ["train", "ppo", ENV, "--runs", str(RUNS), "--episodes", str(EPISODES),
        *[a for s in SETS for a in ("--set", s)], "--quiet"]
HAS_RENDER = all(importlib.util.find_spec(m) for m in ("imageio", "pygame"))


def config(episodes=EPISODES, **agent):
    pairs = [("runs", str(RUNS)), ("episodes", str(episodes)), *parse_set(SETS)]
    return resolve_config("ppo", ENV, overrides=pairs + [(k, str(v)) for k, v in agent.items()])


def run(cfg, out, **kwargs):
    return run_experiment(cfg, out, progress=False, quiet=True, **kwargs)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The uninterrupted PPO experiment (2 runs x 6 episodes), with TensorBoard events written as it trains."""
    root = tmp_path_factory.mktemp("ppo")
    out = run(config(), root / "reference", tensorboard=root / "tb")
    return out, root / "tb"


def test_killed_with_sigkill_then_resumed_equals_uninterrupted(reference, tmp_path, cli):
    """As test_resume: `gymlab train` SIGKILLed after two chunks, then the same command finishes it."""
    out = tmp_path / "killed"
    gate = tmp_path / "never"  # the third chunk waits for this file: the kill lands after 4 episodes
    proc = subprocess.Popen([sys.executable, str(HERE / "interrupted_cli.py"), *ARGS, "--out", str(out)],
                            env={**os.environ, "GYMLAB_TEST_MODE": "gated", "GYMLAB_TEST_GATE": str(gate)},
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 240
    while episodes_saved(out) < 4:
        assert proc.poll() is None, proc.communicate()[1]
        assert time.monotonic() < deadline, "no checkpoint written"
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.communicate(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    meta = json.loads((out / "metadata.json").read_text())
    assert meta["status"] != "complete" and episodes_saved(out) == 4
    code, _, err = cli([*ARGS, "--out", out])
    assert code == 0, err
    assert_same_results(reference[0], out)
    assert json.loads((out / "metadata.json").read_text())["sessions"] == 2


def episodes_saved(out: Path) -> int:
    from safetensors import safe_open

    try:
        with safe_open(str(out / "checkpoint" / "state.safetensors"), framework="numpy") as f:
            return int(f.metadata()["episodes_done"])
    except Exception:  # not written yet
        return 0


def test_continuing_a_folder_equals_the_larger_budget_from_the_start(reference, tmp_path):
    """As test_continue: 3 episodes (a short last chunk of 1) continued to 6 equal 6 from the start."""
    out = run(config(episodes=3), tmp_path / "continued")
    assert (out / "continuation.safetensors").is_file()
    run(config(), out)
    assert_same_results(reference[0], out)
    meta = json.loads((out / "metadata.json").read_text())
    assert meta["status"] == "complete" and meta["episodes_done"] == EPISODES and meta["sessions"] == 2


def test_a_sweep_over_lr_is_one_compiled_program_and_a_cell_equals_train(tmp_path, monkeypatch):
    """As tests/sweep: two lr values are one compile group, one trainer, one chunk program; each cell
    is bit for bit `gymlab train` with its lr."""
    from gymlab.configs import algorithms
    from gymlab.sweeps import run as sweep
    from gymlab.sweeps import spec as sweep_spec

    values = ["1e-3", "3e-4"]
    made_batched, real_batched = [], algorithms.batched
    monkeypatch.setattr(algorithms, "batched", lambda t: made_batched.append(real_batched(t)) or made_batched[-1])
    sets = parse_set(SETS) + [("runs", str(RUNS)), ("episodes", "4")]
    out = tmp_path / "sweep"
    made = sweep.run_sweep("ppo", ENV, out, grid={"lr": values}, overrides=sets, progress=False, quiet=True)
    spec = made["spec"]
    configs = [sweep_spec.cell_config(sweep_spec.spec_base(spec), c["values"]) for c in spec["cells"]]
    assert sweep_spec.group_cells(configs) == [[0, 1]]
    assert sorted(p.name for p in (out / "groups").iterdir()) == ["search-g0"]
    group = files.load_yaml_config(out / "groups" / "search-g0" / "config.yaml")
    assert group["runs"] == 2 * RUNS and len(group["hp"]["lr"]) == 2
    assert len(made_batched) == 1 and list(made_batched[0]._runs) == [2]  # one program: chunks of 2 episodes
    monkeypatch.setattr(algorithms, "batched", real_batched)
    for value in values:
        cfg = resolve_config("ppo", ENV, overrides=sets + [("lr", value)])
        run(cfg, tmp_path / value)
        cell = out / "cells" / f"lr={float(value):.6g}"
        assert results.load(cell).config == cfg.to_dict()
        assert_same_results(tmp_path / value, cell)
    a, b = (results.load(out / "cells" / f"lr={float(v):.6g}").records for v in values)
    assert not a["loss"].equals(b["loss"])  # the cells really trained with different lrs


def test_runs_trained_on_ray_equal_the_local_backend_bit_for_bit(reference, tmp_path):
    """As tests/ray: real Ray in a loopback-only namespace, one worker of 2 CPUs (the local layout of
    2 host devices), the same folder bit for bit as the local backend's."""
    require_netns()
    out = tmp_path / "ray"
    proc = subprocess.run(netns_command([*CLI, *ARGS, "--out", out, "--backend", "ray", "--num-cpus-per-unit", "2"]),
                          env=env(), capture_output=True, text=True, timeout=400)
    assert proc.returncode == 0, proc.stderr[-6000:]
    meta = json.loads((out / "metadata.json").read_text())
    assert meta["status"] == "complete"
    assert_same_results(reference[0], out)


def test_tensorboard_events_read_back_equal_the_records(reference, tmp_path):
    """As test_tensorboard: the events written while training, and an export, read by TensorBoard's own reader."""
    from gymlab.experiments.tensorboard import export_tensorboard

    out, tb = reference
    records = results.load(out).records
    assert records["loss"].notna().all()
    assert_events_match_records(tb, records)
    assert_events_match_records(export_tensorboard(out, tmp_path / "tb"), records)


def test_python_api_train_equals_the_cli(reference, tmp_path):
    """As tests/workflows: gymlab.train with Python values is the CLI's experiment, bit for bit."""
    import gymlab

    res = gymlab.train("ppo", ENV, runs=RUNS, episodes=EPISODES, out=tmp_path / "api", quiet=True,
                       **(TINY | {"lr": np.float32(2.5e-4)}))
    assert isinstance(res, gymlab.Results)
    assert res.config == config(lr=float(np.float32(2.5e-4))).to_dict()
    assert_same_results(reference[0], res.path)
    assert len(res.records) == RUNS * EPISODES and gymlab.load(res.path).summary == res.summary


def test_evaluate_and_render_a_ppo_folder(reference, cli, tmp_path):
    """As test_evaluate_render: greedy evaluation is reproducible; the commands work on a PPO folder."""
    from gymlab.evaluation.evaluate import evaluate

    out = reference[0]
    table = evaluate(out, episodes=3, seed=3)
    assert list(table["run"]) == [0, 1]
    assert ((table["min_length"] >= 1) & (table["max_length"] <= 500)).all()
    np.testing.assert_array_equal(table["mean_length"], table["mean_return"])  # CartPole: reward 1 a step
    pd.testing.assert_frame_equal(table, evaluate(out, episodes=3, seed=3))
    code, stdout, err = cli(["evaluate", out, "--episodes", "3", "--json"])
    assert code == 0, err
    report = json.loads(stdout)
    assert len(report["runs"]) == 2 and report["mean"]["runs"] == 2
    if not HAS_RENDER:
        pytest.skip('render extra missing: pip install "gymlab[render]"')
    import imageio.v3 as iio

    code, _, err = cli(["render", out, "--run", "1", "--out", tmp_path / "run1.gif"])
    assert code == 0, err
    frames = iio.imread(tmp_path / "run1.gif", index=None)
    assert frames.ndim == 4 and frames.shape[1:] == (400, 600, 3) and len(frames) >= 2
